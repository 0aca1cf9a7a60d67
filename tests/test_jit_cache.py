"""The compiled model functions' disk cache (sitl.jit_cache): compiled once, loaded after, never stale, and a
broken or unwritable cache still gives a working function."""

import math
import shutil
import subprocess

import casadi as ca
import pytest

from sitl import jit_cache

COMPILER = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(COMPILER is None, reason="no C compiler")


def _function(scale: float) -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("tiny", [x], [scale * ca.sin(x)], ["x"], ["y"])


def _compiles(monkeypatch) -> list:
    calls: list = []
    real = subprocess.run

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(jit_cache.subprocess, "run", counting)
    return calls


def test_a_function_is_compiled_once_and_then_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv(jit_cache.CACHE_ENV, str(tmp_path))
    calls = _compiles(monkeypatch)
    first = jit_cache.compiled_function(_function(2.0), compiler=COMPILER)
    again = jit_cache.compiled_function(_function(2.0), compiler=COMPILER)
    assert len(calls) == 1 and len(list(tmp_path.glob("tiny-*.so"))) == 1
    assert float(first(0.5)) == float(again(0.5)) == 2.0 * math.sin(0.5)
    # Other equations (another constant in them) are another source, another library: never the stale one.
    other = jit_cache.compiled_function(_function(3.0), compiler=COMPILER)
    assert float(other(0.5)) == 3.0 * math.sin(0.5) and len(calls) == 2


def test_a_library_that_does_not_load_is_built_again(tmp_path, monkeypatch):
    monkeypatch.setenv(jit_cache.CACHE_ENV, str(tmp_path))
    jit_cache.compiled_function(_function(2.0), compiler=COMPILER)
    (library,) = tmp_path.glob("tiny-*.so")
    library.write_bytes(b"not a library")
    calls = _compiles(monkeypatch)
    assert float(jit_cache.compiled_function(_function(2.0), compiler=COMPILER)(0.5)) == 2.0 * math.sin(0.5)
    assert len(calls) == 1 and library.stat().st_size > 1000


@pytest.mark.parametrize("where", ["a file", "off"])
def test_a_cache_that_cannot_be_used_still_gives_a_working_function(tmp_path, monkeypatch, where):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the folder would be")
    monkeypatch.setenv(jit_cache.CACHE_ENV, str(blocked / "jit") if where == "a file" else "off")
    assert float(jit_cache.compiled_function(_function(2.0), compiler=COMPILER)(0.5)) == 2.0 * math.sin(0.5)
    assert jit_cache.cache_directory() is None if where == "off" else not (blocked / "jit").exists()


def test_a_compiler_that_fails_says_so(tmp_path, monkeypatch):
    monkeypatch.setenv(jit_cache.CACHE_ENV, str(tmp_path))
    with pytest.raises(RuntimeError, match="could not compile"):
        jit_cache.compiled_function(_function(2.0), compiler="/bin/false")
