"""The repository's bundled scenarios, vehicles, sweeps and recorded disturbances, shipped
inside the extension and written out on first use to a cache directory (so an installed
package runs them without the repository; the files are plain text to read and copy)."""

from __future__ import annotations

import hashlib
import os
import pathlib

from ._uosl import bundled_files


def assets_dir() -> pathlib.Path:
    """The directory holding the bundled ``scenarios/``, ``vehicles/``, ``sweeps/`` and
    ``disturbances/`` (under ``$XDG_CACHE_HOME/uosl`` or ``~/.cache/uosl``, one directory per
    content, written once)."""
    files = bundled_files()
    digest = hashlib.sha256()
    for name, text in files:
        digest.update(name.encode())
        digest.update(b"\0")
        digest.update(text.encode())
    cache = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    root = cache / "uosl" / f"assets-{digest.hexdigest()[:16]}"
    if not (root / ".complete").exists():
        tmp = root.with_name(root.name + f".partial-{os.getpid()}")
        for name, text in files:
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(text)
        (tmp / ".complete").write_text("")
        try:
            tmp.rename(root)
        except OSError:
            # Another process got there first: its copy is the same content.
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    return root


def bundled_scenario(name: str) -> pathlib.Path:
    """The path of bundled scenario ``name`` (e.g. ``"hover_swing"``, ``"flight_L012"``)."""
    p = assets_dir() / "scenarios" / f"{name.removesuffix('.toml')}.toml"
    if not p.exists():
        names = sorted(q.stem for q in (assets_dir() / "scenarios").glob("*.toml"))
        from ._uosl import ConfigError

        raise ConfigError(f"no bundled scenario {name!r} (bundled: {', '.join(names)})")
    return p


def bundled_sweep(name: str) -> pathlib.Path:
    """The path of bundled sweep ``name`` (e.g. ``"offset_gusts"``)."""
    p = assets_dir() / "sweeps" / f"{name.removesuffix('.toml')}.toml"
    if not p.exists():
        from ._uosl import ConfigError

        raise ConfigError(f"no bundled sweep {name!r}")
    return p
