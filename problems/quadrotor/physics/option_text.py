"""``KIND[:key=value,...]`` option texts (``--holdout``, ``--derivatives``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

__all__ = ["parse_option_text"]


def parse_option_text(
    text: str, what: str, keys: Mapping[str, Callable[[str], object]]
) -> tuple[str, dict[str, object]]:
    """Split ``KIND[:key=value,...]`` into the kind and its typed options.

    Args:
        text: the option text.
        what: names the option in messages (e.g. ``"holdout"``).
        keys: the allowed keys and the type each value is read as (``int``, ``float``).

    Raises:
        ValueError: an item that is not ``key=value`` with an allowed key, or a value that is
            not a number, named with what is expected.
    """
    kind, _, rest = str(text).strip().partition(":")
    options: dict[str, object] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in keys:
            names = list(keys)
            allowed = ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]
            raise ValueError(f"{what} option {item!r}: expected key=value with key {allowed}")
        try:
            options[key] = keys[key](value)
        except ValueError:
            raise ValueError(f"{what} option {key}={value!r}: not a number") from None
    return kind.strip(), options
