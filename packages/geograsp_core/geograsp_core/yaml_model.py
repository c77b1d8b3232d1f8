"""Models saved as YAML files: :class:`YamlModel`, the save and load they share.

A model class defines ``to_dict()`` (plain lists and numbers) and ``from_dict(data, where)`` (which
checks the data and names ``where`` in its errors), and its error type as ``file_error``; the
mixin writes and reads the file. A file that cannot be read or parsed raises ``file_error`` naming
the path, as bad contents do.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import ClassVar

import yaml


class YamlModel(ABC):
    """Save and load a model as a YAML file through its ``to_dict`` and ``from_dict``."""

    file_error: ClassVar[type[Exception]] = ValueError
    file_kind: ClassVar[str] = "model"  # what the file is, in the error message

    @abstractmethod
    def to_dict(self) -> dict:
        """Return the model as plain lists and numbers, as the file holds it."""

    @classmethod
    @abstractmethod
    def from_dict(cls, data, where: str):
        """Return the model of a file's contents ``data``; ``where`` names the file in errors."""

    def save(self, path: Path | str, extra: dict | None = None) -> None:
        """Write the model to ``path``, with ``extra`` sections (a report) after its own."""
        data = self.to_dict()
        if extra:
            data.update(extra)
        Path(path).write_text(yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def load(cls, path: Path | str):
        """Read a model written by :meth:`save` (or by hand in the same format)."""
        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise cls.file_error(f"{path}: cannot read the {cls.file_kind}: {exc}") from exc
        return cls.from_dict(data, str(path))
