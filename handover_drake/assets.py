"""Where the package's own SDF models live, and how a Drake parser finds them.

The models are authored for this project in ``models/sdf/`` (with a ``package.xml``
naming the package ``handover_drake``), so ``package://handover_drake/<file>``
resolves to them. In a wheel they are shipped inside the package as
``handover_drake/models_sdf``; in a source checkout or editable install they are
read from the repository's ``models/sdf``.
"""

from __future__ import annotations

from pathlib import Path

from pydrake.multibody.parsing import Parser

PACKAGE_NAME = "handover_drake"


def models_dir() -> Path:
    """The folder that holds ``package.xml`` and the SDF files."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "models_sdf", here.parent / "models" / "sdf"):
        if (candidate / "package.xml").is_file():
            return candidate
    raise FileNotFoundError(
        f"handover_drake models not found: looked for package.xml in {here / 'models_sdf'} "
        f"and {here.parent / 'models' / 'sdf'}"
    )


def model_url(relative_path: str) -> str:
    """The ``package://`` URL of a model file, e.g. ``model_url('sawyer.sdf')``."""
    path = models_dir() / relative_path
    if not path.is_file():
        raise FileNotFoundError(f"no model file {relative_path!r} in {models_dir()}")
    return f"package://{PACKAGE_NAME}/{relative_path}"


def add_package(parser: Parser) -> Parser:
    """Registers the ``handover_drake`` package with ``parser`` (idempotent) and returns it."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(models_dir()))
    return parser

