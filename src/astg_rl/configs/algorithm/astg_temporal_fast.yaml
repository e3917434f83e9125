# The fast schedule of astg_temporal (issue #11): its SPEC schedule scaled by algorithm/fast_scaling.yaml.
defaults: [astg_temporal, fast_scaling] # algorithm/astg_temporal.yaml, then the fast scaling
