"""Value networks as composable TensorDictModules: ASTG and its ablations, SARL, RGL, SG-DQN, and
CrowdNav's CADRL, LSTM-RL and OM-SARL.

Names are imported on first use: the registries and config dataclasses (``MODELS``, ``ASTGConfig``,
``GRAPH_LAYERS``) without torch, the networks with it.
"""

from astg_rl.lazy import lazy_exports

_EXPORTS = {
    "ACTION_VALUE": "sgdqn", "ASTGConfig": "configs", "CADRLConfig": "configs", "CROWD": "blocks",
    "GRAPH_LAYERS": "layer_registry", "GraphLayer": "layers", "LSTMRLConfig": "configs", "MODELS": "registry",
    "OMSARLConfig": "configs", "RGLConfig": "configs", "ROBOT_NODE": "blocks", "RobotCentricFeatures": "features",
    "SARLConfig": "configs", "SGDQNConfig": "configs", "SPATIAL": "astg", "STATE_VALUE": "blocks",
    "SocialAttention": "blocks", "SpatialGraph": "astg", "TEMPORAL": "astg", "TemporalGraph": "astg",
    "ValueHead": "blocks", "load_model_config": "registry", "make_astg": "astg", "make_cadrl": "cadrl",
    "make_graph_layer": "layers", "make_lstm_rl": "lstm_rl", "make_model": "factory", "make_om_sarl": "sarl",
    "make_rgl": "rgl", "make_sarl": "sarl", "make_sgdqn": "sgdqn", "model_config": "registry",
    "parameter_count": "factory", "register_graph_layer": "layer_registry", "register_model": "registry",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
