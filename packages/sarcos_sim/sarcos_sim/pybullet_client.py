"""PyBullet, imported quietly, and its functions bound to one physics client."""

from __future__ import annotations

from geograsp_core.quiet_import import import_quietly

pybullet = import_quietly("pybullet")


class BoundClient:
    """pybullet functions bound to one physics client (``physicsClientId`` passed for you)."""

    def __init__(self, client: int) -> None:
        self._client = client

    def __getattr__(self, name: str):
        function = getattr(pybullet, name)

        def call(*args, **kwargs):
            return function(*args, physicsClientId=self._client, **kwargs)

        return call
