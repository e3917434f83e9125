# the paper's training world: 5 dynamic + 2 distributed static humans
defaults: [default, _self_] # start from env/default.yaml
scenario: train_mix        # scenario registry name
n_dynamic: 5               # dynamic circle-crossing humans
n_static: 2                # static humans (null: the scenario's own count)
