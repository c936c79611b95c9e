"""Controllers for cooperative flexible arms, installed as ``flexarm.control``."""

__all__: list[str] = []
