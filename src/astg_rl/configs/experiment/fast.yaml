# @package _global_
# Each method's SPEC schedule scaled to about 22 minutes of ASTG training here (issue #11): the shipped policies.
# ${astg_scaled:MODEL,KEY,FACTOR} is KEY of the method's own schedule (configs/algorithm/MODEL.yaml) x FACTOR, rounded.
algorithm:
  il_episodes: ${astg_scaled:${model.name},il_episodes,'1/3'}  # ORCA demonstrations: x1/3 (SPEC 3000 -> 1000, RGL 2000 -> 667)
  il_epochs: ${astg_scaled:${model.name},il_epochs,'2/5'}  # passes over them: 50 -> 20
  rl_episodes: ${astg_scaled:${model.name},rl_episodes,'13/100'}  # RL episodes: 10 000 -> 1300 (an ASTG run: 21-22 minutes here, imitation included)
  updates_per_episode: ${astg_scaled:${model.name},updates_per_episode,'1/5'}  # updates after each episode: x1/5 (100 -> 20, SG-DQN 50 -> 10)
  epsilon_decay_episodes: ${astg_scaled:${model.name},epsilon_decay_episodes,'1/8'}  # exploration decays over 4000 -> 500 RL episodes
  val_every_episodes: ${astg_scaled:${model.name},val_every_episodes,'1/10'}  # validate every 1000 -> 100 RL episodes (time-to-quality curves)
  min_target_copies: 20             # every method copies its target at least 20 times (RGL 1 -> 20, SG-DQN 2 -> 20; ASTG/SARL keep 26)
