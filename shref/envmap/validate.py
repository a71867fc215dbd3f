"""Checks on decoded texels: non-finite and negative radiance are errors unless asked for.

A NaN, infinity or negative texel has no physical meaning as radiance. shref refuses such a
map with an error that says where the first bad texels are, or, on request, replaces them
(``nonfinite="zero"``) or clamps them (``negative="clamp"``), and records that it did.
"""

from __future__ import annotations

import numpy as np

from ..errors import ShrefInputError

__all__ = ["check_texels", "NONFINITE_POLICIES", "NEGATIVE_POLICIES"]

NONFINITE_POLICIES = ("error", "zero")
NEGATIVE_POLICIES = ("error", "clamp", "keep")


def _where(mask: np.ndarray, limit: int = 3) -> str:
    idx = np.argwhere(mask)
    shown = ", ".join(f"(row {int(i[0])}, col {int(i[1])})" for i in idx[:limit])
    more = f" and {len(idx) - limit} more" if len(idx) > limit else ""
    return f"{shown}{more}"


def check_texels(pixels: np.ndarray, path, *, nonfinite: str = "error",
                 negative: str = "error") -> tuple[np.ndarray, dict]:
    """Apply the non-finite and negative policies to (H, W, 3) pixels.

    Returns the (possibly repaired) pixels and a dict of what was changed, for provenance.
    """
    if nonfinite not in NONFINITE_POLICIES:
        raise ValueError(f"nonfinite must be one of {NONFINITE_POLICIES}, got {nonfinite!r}")
    if negative not in NEGATIVE_POLICIES:
        raise ValueError(f"negative must be one of {NEGATIVE_POLICIES}, got {negative!r}")
    px = pixels
    changed: dict = {}
    bad = ~np.isfinite(px).all(axis=-1)
    if bad.any():
        if nonfinite == "error":
            raise ShrefInputError(
                f"{int(bad.sum())} texels are NaN or infinite, at {_where(bad)}; pass "
                "nonfinite='zero' (CLI: --nonfinite zero) to replace them by 0",
                path,
            )
        px = np.where(np.isfinite(px), px, 0.0).astype(np.float32)
        changed["nonfinite_replaced"] = int(bad.sum())
    neg = (px < 0).any(axis=-1)
    if neg.any() and negative != "keep":
        if negative == "error":
            raise ShrefInputError(
                f"{int(neg.sum())} texels have negative radiance (min {float(px.min()):.4g}), "
                f"at {_where(neg)}; pass negative='clamp' (CLI: --negative clamp) to clamp "
                "them to 0",
                path,
            )
        px = np.maximum(px, 0.0).astype(np.float32)
        changed["negative_clamped"] = int(neg.sum())
    return px, changed
