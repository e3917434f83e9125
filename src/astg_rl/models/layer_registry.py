"""The graph layers' names: ``model.spatial_layer``, ``model.temporal_layer`` and ``model.layer`` name an
entry of :data:`GRAPH_LAYERS`. Torch-free: the shipped layers (:mod:`astg_rl.models.layers`) are
imported on their first lookup, so a config naming one is checked without them.
"""

from __future__ import annotations

from astg_rl.config import ConfigError
from astg_rl.lazy import Lazy, Registry

GRAPH_LAYERS = Registry({  # name -> GraphLayer subclass, built as cls(in_dim, out_dim, **layer_kwargs)
    "gat": Lazy("astg_rl.models.layers:GATLayer"),
    "gatv2": Lazy("astg_rl.models.layers:GATv2Layer"),
    "gcn": Lazy("astg_rl.models.layers:RelationGCNLayer"),
    "identity": Lazy("astg_rl.models.layers:IdentityLayer"),
})


def register_graph_layer(name: str, cls: type) -> type:
    """Adds a graph layer class (a :class:`~astg_rl.models.layers.GraphLayer`) under ``name``."""
    GRAPH_LAYERS[name] = cls
    return cls


def check_graph_layer(key: str, name: str) -> None:
    """ConfigError naming the config ``key`` when ``name`` is not a registered graph layer."""
    if name not in GRAPH_LAYERS:
        raise ConfigError(f"{key}: unknown graph layer {name!r}; known: {sorted(GRAPH_LAYERS)} "
                          f"(a layer of your own: register_graph_layer in a module named by plugins=[...])")
