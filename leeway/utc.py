"""UTC timestamps: ISO-8601 text (``...Z``) <-> POSIX seconds."""

from __future__ import annotations

from datetime import UTC, datetime


def parse_utc(text: str) -> float:
    """ISO-8601 UTC timestamp (``...Z``) -> POSIX seconds."""
    text = text.strip()
    if not text.endswith("Z"):
        raise ValueError(f"timestamp {text!r} must be UTC and end in 'Z'")
    dt = datetime.fromisoformat(text[:-1])
    if dt.tzinfo is not None:
        raise ValueError(f"timestamp {text!r} carries a UTC offset before the 'Z'; expected UTC only, "
                         "e.g. 2024-06-15T16:00:00.000Z")
    return dt.replace(tzinfo=UTC).timestamp()


def format_utc(posix: float, decimals: int = 3) -> str:
    dt = datetime.fromtimestamp(round(posix, decimals), tz=UTC)
    text = dt.strftime("%Y-%m-%dT%H:%M:%S")
    if decimals:
        text += f".{dt.microsecond // 10 ** (6 - decimals):0{decimals}d}"
    return text + "Z"

