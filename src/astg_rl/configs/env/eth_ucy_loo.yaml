# training among recorded pedestrians, leave-one-out: every ETH/UCY scene but env.recording.held_out, with zara3 and uni_examples
defaults: [eth_ucy, _self_] # start from env/eth_ucy.yaml
scenario: eth_ucy_loo      # the training scenes of the leave-one-out protocol; the held-out one is tested
recording:
  held_out: zara1          # the scene left out of training and tested on: eth, hotel, univ, zara1 or zara2
