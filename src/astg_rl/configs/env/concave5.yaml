# 5 dynamic + 5 static humans on a half circle opening to the robot (CO)
defaults: [default, _self_] # start from env/default.yaml
scenario: concave5         # scenario registry name
n_dynamic: 5               # dynamic circle-crossing humans
n_static: null             # static humans (null: the scenario's own count)
