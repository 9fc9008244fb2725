"""The progress bar of long work (a simulation's steps, a sweep's runs): tqdm on stderr, or None."""

from __future__ import annotations

from typing import Any

__all__ = ["progress_bar"]


def progress_bar(total: int, enabled: bool, unit: str = "step", desc: str = "simulating", **options: Any) -> Any:
    """A tqdm bar over ``total`` units (refreshed at most every 0.5 s), or None when not ``enabled``."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, mininterval=0.5, **options)
