# CSV only: run_dir/log.csv (one row per logging point; keys train/…, eval/…, time/…).
backend: csv                      # csv, or wandb (which writes the CSV too)
project: astg-rl                  # wandb project (unused by csv)
mode: disabled                    # wandb mode (unused by csv)
