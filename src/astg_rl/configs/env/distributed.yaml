# 5 dynamic + m static humans uniform in a 3 m disk (DS)
defaults: [default, _self_] # start from env/default.yaml
scenario: distributed      # scenario registry name
n_dynamic: 5               # dynamic circle-crossing humans
n_static: 5                # static humans (null: the scenario's own count)
