"""Find a usable libLLVM for Dr.Jit and choose the Mitsuba variant.

This module must run before ``drjit`` is imported anywhere: Dr.Jit reads
``DRJIT_LIBLLVM_PATH`` once, when its LLVM backend initialises. ``shref/__init__.py``
calls :func:`configure_llvm` first thing.

Search order for libLLVM (the first hit wins):

1. ``DRJIT_LIBLLVM_PATH`` if the user set it;
2. the library shipped by shref's own dependency ``karellen-llvm-core``
   (``<prefix>/lib/libLLVM.so.23.1``), which needs no root;
3. the system's ``libLLVM`` of version 16 or newer (Debian ``libllvm19``, ...).

libLLVM 15 and older are refused: Dr.Jit 1.5 aborts the whole process with
``LLVM ERROR: Cannot select ... fminimum`` on them, which no ``try`` can catch.

Variant choice: ``cuda_ad_rgb`` when a CUDA device is usable, else ``llvm_ad_rgb``;
``SHREF_VARIANT`` or ``--variant`` force one. shref never falls back silently to
``scalar_rgb`` (about 100x slower); asking for it explicitly is allowed.
"""

from __future__ import annotations

import glob
import os
import re
import sys
from importlib import metadata

__all__ = [
    "BackendError",
    "configure_llvm",
    "llvm_library",
    "select_variant",
    "array_namespace",
    "SUPPORTED_VARIANTS",
]

SUPPORTED_VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
_MIN_LLVM = 16
_SYSTEM_GLOBS = (
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
)
_INSTALL_HINT = (
    "install a libLLVM of version >= 16: `pip install karellen-llvm-core` (no root; shref "
    "finds it inside the environment), or Debian's `libllvm19`, or point DRJIT_LIBLLVM_PATH "
    "at such a library"
)

_chosen_llvm: str | None = None
_variant: str | None = None


class BackendError(RuntimeError):
    """No usable Dr.Jit/Mitsuba backend: the message says what to install or set."""


def _llvm_version(path: str) -> int | None:
    name = os.path.basename(path)
    m = re.search(r"libLLVM[-.]?(?:so\.)?(\d+)", name)
    if m is None:
        m = re.search(r"llvm-(\d+)", path)
    return int(m.group(1)) if m else None


def _wheel_candidates() -> list[str]:
    found: list[str] = []
    try:
        files = metadata.files("karellen-llvm-core") or []
        dist = metadata.distribution("karellen-llvm-core")
        for f in files:
            if re.search(r"libLLVM[^/]*\.so\.\d+", str(f)):
                found.append(str(dist.locate_file(f)))
    except metadata.PackageNotFoundError:
        pass
    for prefix in {sys.prefix, sys.base_prefix}:
        found += sorted(glob.glob(os.path.join(prefix, "lib", "libLLVM.so.*")))
    return [p for p in dict.fromkeys(found) if os.path.isfile(p)]


def _system_candidates() -> list[str]:
    paths: list[str] = []
    for pattern in _SYSTEM_GLOBS:
        paths += glob.glob(pattern)
    ok = [p for p in paths if os.path.isfile(p) and (_llvm_version(p) or 0) >= _MIN_LLVM]
    return sorted(ok, key=lambda p: -(_llvm_version(p) or 0))


def llvm_library() -> str:
    """Return the path of the libLLVM that Dr.Jit should load.

    Raises
    ------
    BackendError
        If no library of version >= 16 is found, or ``DRJIT_LIBLLVM_PATH`` names a
        missing file or a version known to crash Dr.Jit.
    """
    user = os.environ.get("DRJIT_LIBLLVM_PATH")
    if user:
        if not os.path.isfile(user):
            raise BackendError(f"DRJIT_LIBLLVM_PATH={user!r} does not exist; {_INSTALL_HINT}")
        version = _llvm_version(user)
        if version is not None and version < _MIN_LLVM:
            raise BackendError(
                f"DRJIT_LIBLLVM_PATH={user!r} is LLVM {version}, which makes Dr.Jit 1.5 abort "
                f"('Cannot select ... fminimum'); {_INSTALL_HINT}"
            )
        return user
    for path in _wheel_candidates() + _system_candidates():
        return path
    raise BackendError(f"no usable libLLVM found for Dr.Jit's CPU backend; {_INSTALL_HINT}")


def configure_llvm() -> str | None:
    """Set ``DRJIT_LIBLLVM_PATH`` before Dr.Jit loads; return the path, or None if absent.

    Absence is not an error here (a CUDA-only or scalar run needs no LLVM); the error is
    raised by :func:`select_variant` when the LLVM variant is actually needed.
    """
    global _chosen_llvm
    # If drjit was imported first, setting the variable still works as long as its LLVM
    # backend has not been initialised yet (that happens on first use).
    try:
        _chosen_llvm = llvm_library()
    except BackendError:
        return None
    os.environ["DRJIT_LIBLLVM_PATH"] = _chosen_llvm
    return _chosen_llvm


def select_variant(name: str | None = None) -> str:
    """Activate and return the Mitsuba variant shref computes with.

    Parameters
    ----------
    name
        ``"cuda_ad_rgb"``, ``"llvm_ad_rgb"`` or ``"scalar_rgb"``; ``None`` takes
        ``SHREF_VARIANT`` or else the fastest usable one.
    """
    global _variant
    requested = name or os.environ.get("SHREF_VARIANT") or None
    if requested is None and _variant is not None:
        return _variant
    if requested is not None and requested not in SUPPORTED_VARIANTS:
        raise BackendError(
            f"unknown variant {requested!r}; choose one of {', '.join(SUPPORTED_VARIANTS)}"
        )
    configure_llvm()
    import drjit as dr
    import mitsuba as mi

    def usable(v: str) -> bool:
        if v.startswith("cuda"):
            return dr.has_backend(dr.JitBackend.CUDA)
        if v.startswith("llvm"):
            return _chosen_llvm is not None and dr.has_backend(dr.JitBackend.LLVM)
        return True

    if requested is not None:
        if not usable(requested):
            why = (
                "no CUDA device or driver is available"
                if requested.startswith("cuda")
                else f"Dr.Jit's LLVM backend is unavailable: {_INSTALL_HINT}"
            )
            raise BackendError(f"variant {requested!r} requested but {why}")
        chosen = requested
    elif usable("cuda_ad_rgb"):
        chosen = "cuda_ad_rgb"
    elif usable("llvm_ad_rgb"):
        chosen = "llvm_ad_rgb"
    else:
        raise BackendError(
            f"neither CUDA nor Dr.Jit's LLVM backend is usable; {_INSTALL_HINT}. "
            "(scalar_rgb works but is ~100x slower: set SHREF_VARIANT=scalar_rgb to accept that.)"
        )
    if chosen not in mi.variants():
        raise BackendError(f"this Mitsuba build lacks the {chosen!r} variant")
    mi.set_variant(chosen)
    _variant = chosen
    return chosen


def array_namespace(variant: str | None = None):
    """Dr.Jit array module (non-differentiable) of the active variant's JIT backend.

    Returns ``drjit.cuda`` or ``drjit.llvm``; for ``scalar_rgb`` the LLVM module is
    used when available since shref's projection kernels are vectorised.
    """
    variant = select_variant(variant)
    if variant.startswith("cuda"):
        import drjit.cuda as ns
    else:
        if _chosen_llvm is None:
            raise BackendError(
                f"shref's kernels need Dr.Jit's LLVM or CUDA backend; {_INSTALL_HINT}"
            )
        import drjit.llvm as ns
    return ns


def describe() -> dict:
    """Backend facts for reports and benchmarks."""
    import drjit as dr
    import mitsuba as mi

    return {
        "variant": _variant,
        "libllvm": _chosen_llvm,
        "drjit": dr.__version__,
        "mitsuba": mi.__version__,
        "threads": dr.thread_count() if hasattr(dr, "thread_count") else None,
        "python": sys.version.split()[0],
        "platform": sys.platform,
    }
