# @package _global_
# Each method's SPEC schedule scaled to about 22 minutes of ASTG training here (issue #11): the shipped policies.
defaults:
  - override /algorithm: ${model}_fast   # configs/algorithm/<model>_fast.yaml
