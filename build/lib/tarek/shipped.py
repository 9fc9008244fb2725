"""Where tarek's shipped files are: the experiment configs (``configs/``), the URDFs (``urdf/``)
and the recorded data (``data/``).

In a checkout, and in an editable install (``pip install -e .``), they are the repository's own
folders. An installed wheel (``pip install .``) carries them inside the package, under
``tarek/shipped/`` (pyproject.toml maps the three folders there). Configs name URDFs and data
relative to this root (``robot: urdf/two_link_arm.urdf``), so both layouts read the same configs.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SHIPPED_ROOT"]

_PACKAGE = Path(__file__).resolve().parent

#: the folder holding configs/, urdf/ and data/
SHIPPED_ROOT = _PACKAGE / "shipped" if (_PACKAGE / "shipped" / "configs").is_dir() else _PACKAGE.parent
