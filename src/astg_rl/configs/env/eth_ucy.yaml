# recorded pedestrians (ETH/UCY): one scene replayed, the robot across its main flow (docs/real-crowds.md)
defaults: [default, _self_] # start from env/default.yaml
scenario: zara1            # eth, hotel, univ, zara1 or zara2 (zara3, uni_examples: training only)
human:
  policy: replay           # the recorded people, who do not react to the robot
robot:
  visible: false           # recorded people cannot see it: the honest setting is the invisible robot
