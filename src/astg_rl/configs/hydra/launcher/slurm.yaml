# hydra/launcher=slurm: each job of a sweep (astg-train -m ...) as a task of one SLURM job array (submitit).
# Any key of hydra-submitit-launcher's submitit_slurm can be overridden too: hydra.launcher.<key>=...
defaults:
  - submitit_slurm                # hydra-submitit-launcher's SLURM launcher (pip install -e ".[cluster]")

partition: null                   # the SLURM partition (-p); null: the cluster's default
timeout_min: 720                  # a job's time limit; longer runs are requeued (see max_num_timeout)
cpus_per_task: 1                  # one core per run (threads=1); the collector backends take more
mem_gb: 4                         # a paper run holds a 100 000-transition buffer; measured in docs/cluster.md
array_parallelism: 16             # runs of the array at once
signal_delay_s: 300               # SIGUSR2 this long before the limit: the run ends its round (~2 min), saves it, is requeued
max_num_timeout: 20               # requeues after a time limit or a preemption (a paper run: ~10 h of 12 h jobs)
