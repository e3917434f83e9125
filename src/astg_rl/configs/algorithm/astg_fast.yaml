# The fast schedule of astg (issue #11): its SPEC schedule scaled by algorithm/fast_scaling.yaml.
defaults: [astg, fast_scaling]    # algorithm/astg.yaml, then the fast scaling
