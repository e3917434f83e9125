# The fast schedule of sarl (issue #11): its SPEC schedule scaled by algorithm/fast_scaling.yaml.
defaults: [sarl, fast_scaling]    # algorithm/sarl.yaml, then the fast scaling
