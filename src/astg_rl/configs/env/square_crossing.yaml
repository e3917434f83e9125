# n dynamic humans crossing a square from one half to the other (CrowdNav's square_crossing)
defaults: [default, _self_] # start from env/default.yaml
scenario: square_crossing  # scenario registry name
n_dynamic: 5               # dynamic square-crossing humans
n_static: null             # static humans (null: the scenario's own count, none)
