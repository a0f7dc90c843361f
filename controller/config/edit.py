"""Changing keys of an arm configuration file in place, keeping the user's comments and layout
(tomlkit): only the values given change; a key that was not there is added at the end of its
table. The file is replaced only once the changed text loads as a configuration (ConfigError
otherwise, and the file is left as it was)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

from reachctl.controller.config.load import load_config
from reachctl.controller.errors import ConfigError


def changed_text(path: Path, joints: Mapping[str, Mapping[str, object]]) -> str:
    """The text of configuration ``path`` with each ``[[joints]]`` entry named in ``joints``
    given those keys' values."""
    import tomlkit  # here, not at the top: only calibration edits a file, every command starts
    import tomlkit.exceptions

    text = path.read_text(encoding="utf-8")
    try:
        document = tomlkit.parse(text)
    except tomlkit.exceptions.ParseError as exc:
        raise ConfigError(path, "TOML syntax", str(exc)) from None
    entries = {entry.get("name"): entry for entry in document.get("joints", [])}
    for name, values in joints.items():
        if name not in entries:
            raise ConfigError(path, "joints", f"no [[joints]] entry named {name!r}")
        for key, value in values.items():
            entries[name][key] = value
    return str(tomlkit.dumps(document))


def write_joint_keys(
    path: str | Path,
    joints: Mapping[str, Mapping[str, object]],
    model_path: str | Path | None = None,
) -> str:
    """Set keys of the ``[[joints]]`` entries of configuration ``path`` (joint name -> key ->
    value) and replace the file, once the new text loads (with ``model_path`` instead of its
    model, as load_config takes it); the text written."""
    path = Path(path)
    text = changed_text(path, joints)
    handle, draft = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".toml", dir=path.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(text)
        try:
            load_config(draft, model_path)
        except ConfigError as exc:
            raise ConfigError(path, exc.key, exc.problem) from None
        os.chmod(draft, path.stat().st_mode & 0o777)
        os.replace(draft, path)
    except BaseException:
        Path(draft).unlink(missing_ok=True)
        raise
    return text
