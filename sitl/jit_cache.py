"""The model's compiled functions, cached on disk so that a process compiles them once, not at every start.

Compiling the model's two functions through the C compiler took about 2 s of every `sitl`, every in-process
run and every test that builds a model (issue 23's profile). The C source CasADi generates for a function
is a pure function of the equations and the boat's parameters, so the library compiled from it is keyed
by a hash of that source, the CasADi version, the compiler, its flags and the machine: a change to any of
them is a new key, and an old library is never loaded for new equations.

Where: `$SAILSITL_CACHE` when set (`off` turns the cache off), else `$XDG_CACHE_HOME/sailsitl/jit`, else
`~/.cache/sailsitl/jit`. A cache that cannot be written, or a library in it that does not load (a torn
file, another machine's), is passed over: the function is compiled into a private temporary folder, as
before the cache, and the caller still gets a working function.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

__all__ = ["CACHE_ENV", "cache_directory", "compiled_function"]

CACHE_ENV = "SAILSITL_CACHE"
FLAGS = ("-O2", "-fPIC", "-shared")


def cache_directory() -> Path | None:
    """The cache's folder (not created here), or None when the cache is off."""
    chosen = os.environ.get(CACHE_ENV)
    if chosen is not None:
        return None if chosen.strip().lower() in ("", "off", "0", "none") else Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "sailsitl" / "jit"


def compiled_function(function: ca.Function, *, compiler: str) -> ca.Function:
    """`function` compiled to native code with `compiler`: from the cache when it holds this source's library,
    else compiled (into the cache when it can be written). Raises RuntimeError when the compiler fails."""
    name = function.name()
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    generator.add(function)
    source = generator.dump()
    key = hashlib.sha256(
        "\n".join(
            [source, ca.CasadiMeta.version(), compiler, " ".join(FLAGS), platform.machine(), platform.system()]
        ).encode()
    ).hexdigest()[:24]
    directory = cache_directory()
    if directory is not None:
        library = directory / f"{name}-{key}.so"
        if library.exists():
            with contextlib.suppress(RuntimeError):
                return ca.external(name, str(library))
            with contextlib.suppress(OSError):  # it does not load: build it again
                library.unlink()
        with contextlib.suppress(OSError):
            directory.mkdir(parents=True, exist_ok=True)
            _build(source, name, compiler, library)
            return ca.external(name, str(library))
    private = tempfile.mkdtemp(prefix="sailsitl-jit-")
    try:
        library = Path(private) / f"{name}.so"
        _build(source, name, compiler, library)
        return ca.external(name, str(library))  # loaded: POSIX lets the file go
    finally:
        shutil.rmtree(private, ignore_errors=True)


def _build(source: str, name: str, compiler: str, library: Path) -> None:
    """Compile next to `library` and move it there in one step, so a concurrent start (sitl and an in-process
    run side by side) never loads a half-written file."""
    work = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=library.parent))
    try:
        c_file, built = work / f"{name}.c", work / f"{name}.so"
        c_file.write_text(source, encoding="utf-8")
        result = subprocess.run(
            [compiler, *FLAGS, str(c_file), "-o", str(built), "-lm"], capture_output=True, text=True, check=False
        )
        if result.returncode != 0:
            raise RuntimeError(f"{compiler} could not compile {name}: {result.stderr.strip()[-500:]}")
        os.replace(built, library)
    finally:
        shutil.rmtree(work, ignore_errors=True)
