"""Progress-line formatting shared by the long runs (studies, tunes)."""

from __future__ import annotations


def clock_text(seconds: float) -> str:
    """``seconds`` as ``M:SS`` (minutes unbounded, negative as 0:00), for elapsed times and ETAs."""
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"
