"""UTC timestamps: ISO-8601 text (``...Z``, or with a UTC offset when read) <-> POSIX seconds."""

from __future__ import annotations

from datetime import UTC, datetime


def parse_utc(text: str) -> float:
    """ISO-8601 timestamp -> POSIX seconds: UTC (``...Z``) or with a UTC offset (``+02:00``,
    ``-0330``), converted to UTC; a time without either (local time of an unknown zone) is refused."""
    text = text.strip()
    if text.endswith("Z"):
        dt = datetime.fromisoformat(text[:-1])
        if dt.tzinfo is not None:
            raise ValueError(f"timestamp {text!r} carries a UTC offset before the 'Z'; expected UTC only, "
                             "e.g. 2024-06-15T16:00:00.000Z")
        return dt.replace(tzinfo=UTC).timestamp()
    try:
        dt = datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(f"timestamp {text!r} is not ISO-8601; expected e.g. 2024-06-15T16:00:00Z or "
                         "2024-06-15T18:00:00+02:00") from None
    if dt.tzinfo is None:
        raise ValueError(f"timestamp {text!r} must be UTC and end in 'Z', or carry its UTC offset (e.g. +02:00)")
    return dt.astimezone(UTC).timestamp()


def format_utc(posix: float, decimals: int = 3) -> str:
    dt = datetime.fromtimestamp(round(posix, decimals), tz=UTC)
    text = dt.strftime("%Y-%m-%dT%H:%M:%S")
    if decimals:
        text += f".{dt.microsecond // 10 ** (6 - decimals):0{decimals}d}"
    return text + "Z"

