"""Compile generated C into a shared library, cached by content hash.

``shared_library(sources, name)`` writes the given C sources into ``<cache>/lib/<hash>/`` and
compiles them with the system C compiler (``$CC``, else ``cc``/``gcc``/``clang``) at ``-O3`` for
this processor (``-march=native``: AVX made the Panda filters' products 1.4x faster); the hash
covers the sources, the flags, the compiler's version and the processor, so the same code is
compiled once per machine and found again in a later process, and a cache folder shared with
another kind of processor never hands it a library it cannot run. ``portable=True`` leaves out
``-march=native``, for a library that runs on other x86-64 processors (a sweep's remote workers).

A library compiled elsewhere for the same sources can be handed to the build context
(``BuildContext.provide_library``); ``shared_library`` then returns it without a compiler.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import time
from functools import cache
from pathlib import Path

from tarek.errors import BuildError
from tarek.store.build_context import current
from tarek.store.cache import cached_entry, content_hash

__all__ = [
    "c_compiler",
    "cxx_compiler",
    "compiler_version",
    "run_build",
    "shared_library",
    "sources_key",
    "processor",
    "EXACT_FP_FLAGS",
    "FLAGS",
    "PORTABLE_FLAGS",
]

#: IEEE arithmetic as written, on any processor: no contraction into fused multiply-adds (clang's
#: default with -std=c99 is to contract within an expression), and no basic-block (SLP)
#: vectorization, whose fmaddsub/fmsubadd patterns GCC 12 emits even with -ffp-contract=off
#: (AVX-512 or FMA processors; it made the Panda's filter differ by an ulp between two builds of
#: the same code: tests/test_compiler_flags.py)
EXACT_FP_FLAGS = ("-ffp-contract=off", "-fno-tree-slp-vectorize")
FLAGS = (
    "-O3",
    "-march=native",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-fno-math-errno",
    "-std=c99",
    *EXACT_FP_FLAGS,
)
PORTABLE_FLAGS = tuple(flag for flag in FLAGS if flag != "-march=native")


def _find(variable: str, names: tuple[str, ...]) -> str | None:
    for name in (os.environ.get(variable), *names):
        if name and shutil.which(name):
            return name
    return None


def c_compiler() -> str | None:
    """The C compiler: ``$CC``, else ``cc``/``gcc``/``clang`` on PATH, else None."""
    return _find("CC", ("cc", "gcc", "clang"))


def cxx_compiler() -> str | None:
    """The C++ compiler: ``$CXX``, else ``c++``/``g++``/``clang++`` on PATH, else None."""
    return _find("CXX", ("c++", "g++", "clang++"))


@cache
def compiler_version(compiler: str) -> str:
    """What ``compiler --version`` prints (part of every cache key)."""
    return subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout


def run_build(cmd: list[str], what: str, env: dict[str, str] | None = None) -> None:
    """Run a compiler (or generator) command, with ``env`` added to the environment; a failure is a
    BuildError with the command and its error output."""
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=None if env is None else {**os.environ, **env})
    except OSError as exc:  # not a failure to write anything: the program itself cannot be started
        why = exc.strerror or str(exc)
        hint = ""
        if isinstance(exc, PermissionError):
            hint = (
                "; it is not executable, or its folder is on a mount that forbids running programs "
                "(noexec): set TAREK_CACHE_DIR to a folder where programs may run"
            )
        raise BuildError(f"{what}: cannot run {cmd[0]} ({why}){hint}") from None
    if proc.returncode != 0:
        raise BuildError(f"{what} failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr[-4000:]}")


@cache
def processor() -> str:
    """What -march=native compiles for: the machine, CPU model and feature flags."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        return platform.machine() + "".join(
            sorted({line for line in lines if line.startswith(("model name", "flags"))})
        )
    except OSError:
        return platform.machine() + platform.processor()


def sources_key(sources: dict[str, str]) -> str:
    """The content hash of a set of sources (file name -> text)."""
    return content_hash([f"{k}\n{v}" for k, v in sorted(sources.items())])


def shared_library(
    sources: dict[str, str], name: str = "loop", portable: bool = False, flags: tuple[str, ...] = ()
) -> tuple[Path, float]:
    """Compile ``sources`` (file name -> C text) into ``<name>.so`` (with the extra ``flags``:
    include folders and libraries it links, part of the key); returns its path and the seconds
    spent compiling now (0.0 when it was cached or provided)."""
    extra = tuple(flags)
    context = current()
    given = context.provided.get(sources_key(sources))
    if given is not None:
        return given, 0.0
    cc = c_compiler()
    if cc is None:
        context.check_builds_allowed(f"the compiled {name}")
        raise BuildError("no C compiler found (set CC or install gcc), or run with backend: vm")
    options = PORTABLE_FLAGS if portable else FLAGS
    key = content_hash(
        [sources_key(sources), *options, *extra, compiler_version(cc), "portable" if portable else processor()]
    )
    spent = 0.0

    def build(folder: Path) -> None:
        nonlocal spent
        print(
            f"tarek: compiling the generated {name} ({sum(map(len, sources.values())) // 1024} KB of C; "
            "cached afterwards) ...",
            file=sys.stderr,
            flush=True,
        )
        start = time.perf_counter()
        for file, text in sources.items():
            (folder / file).write_text(text)
        c_files = [str(folder / f) for f in sources if f.endswith(".c")]
        run_build(
            [cc, *options, f"-I{folder}", *c_files, "-o", str(folder / f"{name}.so"), *extra, "-lm"], "C compilation"
        )
        spent = time.perf_counter() - start

    folder, _ = cached_entry("lib", key, build, [f"{name}.so"])
    return folder / f"{name}.so", spent
