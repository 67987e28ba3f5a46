"""One registry mechanism for every pluggable family (scenes, robots, trackers, grounders...).

    SCENES = Registry("scene")

    @SCENES.register("valve")
    def make_valve(...): ...

    SCENES.make("valve", ...)   # unknown names raise UserError listing the valid ones
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from telekit.errors import UserError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Name → factory map with helpful errors."""

    def __init__(self, family: str) -> None:
        self.family = family
        self._factories: dict[str, Callable[..., T]] = {}

    def register(self, name: str) -> Callable[[Callable[..., T]], Callable[..., T]]:
        def decorator(factory: Callable[..., T]) -> Callable[..., T]:
            if name in self._factories:
                raise ValueError(f"{self.family} {name!r} registered twice")
            self._factories[name] = factory
            return factory

        return decorator

    def names(self) -> list[str]:
        return sorted(self._factories)

    def get(self, name: str) -> Callable[..., T]:
        try:
            return self._factories[name]
        except KeyError:
            valid = ", ".join(self.names()) or "(none registered)"
            raise UserError(f"unknown {self.family} {name!r}; valid: {valid}") from None

    def make(self, name: str, *args: Any, **kwargs: Any) -> T:
        return self.get(name)(*args, **kwargs)
