"""What an exported policy file holds (its inputs, outputs, metadata key and format) and its error type.
Torch-free, so that ``astg-export`` checks its arguments before it imports the exporter
(:mod:`astg_rl.policies.export`); :mod:`astg_rl.deploy` reads the same layout from the file itself.
"""

from __future__ import annotations

from astg_rl.envs.layout import OBSERVATION_KEYS

METADATA_KEY = "astg_rl"  # the JSON entry of the ONNX model's metadata_props
FORMAT = 1  # the metadata's layout; a runtime refuses a file of a format it does not know
INPUTS = tuple("/".join(key) if isinstance(key, tuple) else key for key in OBSERVATION_KEYS)
OUTPUTS = ("action", "value", "index")
MAX_HUMANS_LIMIT = 1000  # an export is sized for at most this many humans


class ExportError(Exception):
    """A policy that cannot be exported, or an export that does not act as its policy: one line naming
    the part."""


def check_max_humans(max_humans) -> None:
    """ExportError unless ``max_humans`` (``--max-humans``) is None or a whole number in [1, MAX_HUMANS_LIMIT]."""
    if max_humans is not None and (isinstance(max_humans, bool) or not isinstance(max_humans, int)
                                   or not 1 <= max_humans <= MAX_HUMANS_LIMIT):
        raise ExportError(f"--max-humans: must be a whole number in [1, {MAX_HUMANS_LIMIT}], got {max_humans!r}")
