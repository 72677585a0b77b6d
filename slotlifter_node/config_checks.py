"""Range checks shared by the configs' `__post_init__`; each error names the class and field."""

from __future__ import annotations


def require_positive(config, *names: str) -> None:
    for name in names:
        if not getattr(config, name) > 0:
            raise ValueError(f"{type(config).__name__}.{name} must be positive, got {getattr(config, name)!r}")
