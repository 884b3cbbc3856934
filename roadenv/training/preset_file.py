"""Presets from a TOML file, for one command: ``train.py --preset-file FILE --preset NAME``.

A preset file defines presets as TOML tables, each a variant of a shipped preset
(:data:`~roadenv.training.presets.PRESETS`) or of a preset defined above it in the
same file (``base``)::

    [ppo-v1]                # the preset's name
    base = "ppo-full"       # the preset it varies
    timesteps = 6_000_000
    env = { obs_mode = "sensors", preview_points = 10, preview_distance = 3.0, preview_rear = true }
    residual = { law = "preview_lqr_kf", scale = 0.5 }

    [res-a]
    base = "ppo-v1"
    log_std_init = -1.5
    residual = { scale = 1.0 }   # over ppo-v1's residual: the law and the rest stay

Every other key is a preset field, named and typed as in a run's ``config.json``
(``hyperparameters``). A table (``env``, ``normalize``, ``residual``, ``residual.env``)
is merged key by key over the base's; any other value replaces the base's. A name may
not be a shipped preset's. The file's presets are for the command that reads it: the
registry of shipped presets is never changed, nothing in the file is evaluated as
code, and a run trained from a file's preset records every hyperparameter in its
``config.json``, so ``--resume`` needs no file.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from roadenv._io import read_toml
from roadenv.training.presets import PRESETS, Preset, preset_from_dict, preset_to_dict

#: The key of a preset's table that names the preset it varies.
BASE = "base"


class PresetFileError(ValueError):
    """A preset file that cannot be read (one line: the file, the preset, the field)."""


def load_preset_file(path: str | os.PathLike[str]) -> dict[str, Preset]:
    """The presets a TOML file defines, by name, in the file's order (module docstring).

    Raises:
        PresetFileError: a missing file, bad TOML, a value that is not a table, a name
            that is a shipped preset's, an unknown ``base``, or a bad field (naming
            the file, the preset and the field).
    """
    doc = read_toml(path, PresetFileError, "preset file")
    if not doc:
        raise PresetFileError(f"{path}: defines no preset (a preset is a [NAME] table)")
    return presets_from_tables(doc, str(path))


def presets_from_tables(tables: Mapping[str, Any], source: str) -> dict[str, Preset]:
    """The presets of a preset file's parsed TOML document (see :func:`load_preset_file`)."""
    out: dict[str, Preset] = {}
    for name, table in tables.items():
        where = f"{source}: [{name}]"
        if not isinstance(table, Mapping):
            raise PresetFileError(
                f"{where}: a preset is a table of its fields, got {table!r} (write [{name}] "
                "and its fields below it)"
            )
        if name in PRESETS:
            raise PresetFileError(f"{where}: is a shipped preset; give the variant another name")
        if "name" in table:
            raise PresetFileError(f"{where}: the table's name is the preset's; remove 'name'")
        base_name = table.get(BASE)
        known = {**PRESETS, **out}
        if base_name not in known:
            raise PresetFileError(
                f"{where}: {BASE} must name a shipped preset or one above it in the file, got "
                f"{base_name!r}; valid: {', '.join(known)}"
            )
        base = known[base_name]
        fields = {k: v for k, v in table.items() if k != BASE}
        values = _merge(preset_to_dict(base), {**fields, "name": name})
        try:
            out[name] = preset_from_dict(base.algo, values)
        except ValueError as exc:
            raise PresetFileError(f"{where}: {exc}") from exc
    return out


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on ``base``: a table merges key by key into the base's table, any
    other value (or a table where the base has none) replaces the base's."""
    out = dict(base)
    for key, value in over.items():
        old = out.get(key)
        if isinstance(value, Mapping) and isinstance(old, Mapping):
            out[key] = _merge(old, value)
        else:
            out[key] = value
    return out
