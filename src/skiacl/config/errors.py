"""The one exception of the configuration layer: :class:`ConfigError`."""
from __future__ import annotations

from typing import Iterable

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """A parameter or configuration file (or an override) is invalid.

    ``problems`` holds one line per problem; ``str(err)`` lists them all.
    """

    def __init__(self, problems: str | Iterable[str], source_name: str | None = None):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        self.source_name = source_name
        if len(self.problems) == 1:
            msg = self.problems[0]
        else:
            head = f"{len(self.problems)} problems" + (f" in {source_name}" if source_name else "")
            msg = head + ":\n" + "\n".join("  " + p for p in self.problems)
        super().__init__(msg)
