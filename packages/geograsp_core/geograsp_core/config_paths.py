"""Where the project's configuration lives (``config/``: arm model, node parameters, scenarios)."""

from __future__ import annotations

import os
from pathlib import Path

CONFIG_ENV = "GEOGRASP_CONFIG_DIR"


def config_dir() -> Path:
    """Return the configuration folder.

    Order: ``$GEOGRASP_CONFIG_DIR``; the repository's ``config/`` (source checkout or editable
    install); the ``config/`` installed into this package's ament share folder (colcon install).
    """
    override = os.environ.get(CONFIG_ENV)
    if override:
        return Path(override)
    repo_config = Path(__file__).resolve().parents[3] / "config"
    if (repo_config / "sarcos_arm.yaml").is_file():
        return repo_config
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("geograsp_core")) / "config"
    except (ImportError, LookupError) as exc:  # PackageNotFoundError derives from LookupError
        raise FileNotFoundError(
            f"cannot find the geograsp config folder; set {CONFIG_ENV} to the repository's config/"
            " directory"
        ) from exc


def arm_config_path() -> Path:
    return config_dir() / "sarcos_arm.yaml"
