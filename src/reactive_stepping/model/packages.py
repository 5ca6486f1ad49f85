"""Where robot-description packages are installed: ``package://NAME/...`` and ``package = NAME``.

A URDF names its meshes ``package://NAME/path``, ROS style, and a robot TOML may name its URDF
as ``path`` inside an installed package ``NAME`` (e.g. ``example-robot-data``, installed with
``pip install example-robot-data``). :func:`package_directory` finds that package's root, the
directory ``package://NAME/`` stands for, in this order:

1. ``REACTIVE_STEPPING_PACKAGE_PATH``: directories (``os.pathsep``-separated) that hold a
   ``NAME`` directory (a ROS-style workspace of description packages, or a checkout);
2. the installed Python distribution ``NAME``: a cmeel wheel (how example-robot-data ships on
   PyPI) installs its data as ``cmeel.prefix/share/NAME/``; any other distribution is searched
   for a ``NAME/package.xml`` or ``share/NAME`` among its files;
3. ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH`` (``<prefix>/share/NAME``), as ROS resolves them.

Nothing of a package is copied: generated models refer to its files by absolute path.
"""

from __future__ import annotations

import importlib.metadata
import os
from functools import cache
from pathlib import Path

from ..errors import RobotDescriptionError

#: Extra directories holding description packages by name (``os.pathsep``-separated).
PACKAGE_PATH_ENV = "REACTIVE_STEPPING_PACKAGE_PATH"
PACKAGE_URI_PREFIX = "package://"


def _from_distribution(name: str) -> Path | None:
    try:
        distribution = importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        return None
    markers = (f"cmeel.prefix/share/{name}/package.xml", f"share/{name}/package.xml")
    for file in distribution.files or ():
        text = file.as_posix()
        if text in markers or text.endswith(f"/{name}/package.xml"):
            return Path(str(distribution.locate_file(file))).parent.resolve()
    root = Path(str(distribution.locate_file(""))) / "cmeel.prefix" / "share" / name
    return root.resolve() if root.is_dir() else None


def _from_environment(name: str) -> Path | None:
    for variable, suffix in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        for entry in os.environ.get(variable, "").split(os.pathsep):
            if entry:
                candidate = Path(entry) / suffix / name
                if candidate.is_dir():
                    return candidate.resolve()
    return None


@cache
def package_directory(name: str) -> Path:
    """The root directory of the description package ``name`` (what ``package://name/`` means).

    Raises:
        RobotDescriptionError: the package is not found (the message says how to install it).
    """
    explicit = [
        Path(entry) / name
        for entry in os.environ.get(PACKAGE_PATH_ENV, "").split(os.pathsep)
        if entry and (Path(entry) / name).is_dir()
    ]
    found = explicit[0].resolve() if explicit else None
    found = found or _from_distribution(name) or _from_environment(name)
    if found is None:
        raise RobotDescriptionError(
            f"robot-description package {name!r} not found: install it "
            f"(`pip install {name}`; for the shipped robots `pip install "
            f"'reactive-stepping[robots]'`) or put a directory holding {name}/ on "
            f"{PACKAGE_PATH_ENV}"
        )
    return found


def resolve_uri(uri: str, relative_to: Path) -> Path:
    """A URDF file reference as an absolute path: ``package://NAME/rest``, ``file://path``, an
    absolute path, or a path relative to ``relative_to`` (the URDF's directory)."""
    if uri.startswith(PACKAGE_URI_PREFIX):
        name, _, rest = uri[len(PACKAGE_URI_PREFIX) :].partition("/")
        return package_directory(name) / rest
    if uri.startswith("file://"):
        uri = uri[len("file://") :]
    path = Path(uri)
    return path if path.is_absolute() else (relative_to / path).resolve()
