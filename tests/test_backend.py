"""libLLVM discovery and variant selection fail with clear messages, never silently."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from shref import _backend


def test_refuses_llvm15(tmp_path, monkeypatch):
    lib = tmp_path / "libLLVM-15.so.1"
    lib.write_bytes(b"")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(lib))
    with pytest.raises(_backend.BackendError, match="LLVM 15.*fminimum"):
        _backend.llvm_library()


def test_missing_user_path(tmp_path, monkeypatch):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path / "none.so"))
    with pytest.raises(_backend.BackendError, match="does not exist.*karellen-llvm-core"):
        _backend.llvm_library()


def test_finds_a_library_by_itself(monkeypatch):
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    path = _backend.llvm_library()
    assert os.path.isfile(path)
    # without DRJIT_LIBLLVM_PATH only versioned names (libLLVM.so.N, libLLVM-N.so) are
    # candidates, so the version must be known; `or 99` used to pass an unknown one
    version = _backend._llvm_version(path)
    assert version is not None and version >= 16, path


def test_unknown_variant():
    with pytest.raises(_backend.BackendError, match="unknown variant"):
        _backend.select_variant("llvm_ad_spectral")


def test_cli_reports_missing_backend_with_exit_3(tmp_path):
    """A fresh process told to use a nonexistent libLLVM says what to install (exit 3)."""
    env = {**os.environ, "DRJIT_LIBLLVM_PATH": str(tmp_path / "missing.so"),
           "SHREF_VARIANT": "llvm_ad_rgb"}
    r = subprocess.run([sys.executable, "-m", "shref", "project", "builtin:constant",
                        "--order", "1", "-o", str(tmp_path / "c.json")],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "karellen-llvm-core" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "c.json").exists()
