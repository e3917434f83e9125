# wandb beside the CSV; offline by default, logger.mode=online to sync (never in tests or CI).
backend: wandb                    # csv, or wandb (which writes the CSV too)
project: astg-rl                  # wandb project
mode: offline                     # offline, online or disabled
