"""The compiled code's arithmetic is the C source's, on any processor: no fused multiply-add.

tarek's bit-for-bit claims (co-simulation = tarek run, the exported controller = tarek run, a
sweep's worker = the same run here) hold only if every build of the same code rounds the same
way. An FMA rounds a*b+c once instead of twice, so a fused build differs by an ulp that a filter
then grows. GCC 12 fuses even with -ffp-contract=off: its basic-block (SLP) vectorizer turns an
alternating a*b-c / a*b+c pair into vfmaddsub (AVX-512 or FMA processors); clang contracts
within an expression unless told -ffp-contract=off. The Panda filter's exported controller
differed from tarek run by 1 ulp after 80 samples that way, because inlining decided where the
pattern formed. Checked on the instructions the compiler writes (objdump), with a control that
does fuse, so the check can fail.
"""

from __future__ import annotations

import platform
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tarek.codegen.compiler import FLAGS, c_compiler
from tarek.codegen.loop import ClosedLoop
from tarek.config.build import load_experiment

pytestmark = pytest.mark.skipif(
    platform.machine() != "x86_64" or c_compiler() is None or shutil.which("objdump") is None,
    reason="x86-64 with a C compiler and objdump",
)

#: an alternating multiply-subtract / multiply-add, the shape GCC 12's SLP pattern fuses
ADDSUB = """
void f(double *restrict a, const double *restrict b, const double *restrict c, const double *restrict d) {
  a[0] = b[0] * c[0] - d[0];
  a[1] = b[1] * c[1] + d[1];
  a[2] = b[2] * c[2] - d[2];
  a[3] = b[3] * c[3] + d[3];
}
"""
FUSED = re.compile(r"\bv?fn?m(add|sub)\w*(pd|ps|sd|ss)\b")


def _fused(path: Path) -> list[str]:
    text = subprocess.run(["objdump", "-d", str(path)], capture_output=True, text=True, check=True).stdout
    return sorted({m.group(0) for m in FUSED.finditer(text)})


def _has_fma() -> bool:
    return " fma " in f" {Path('/proc/cpuinfo').read_text().replace(chr(10), ' ')} "


def test_flags_keep_multiply_and_add_apart(tmp_path):
    source = tmp_path / "addsub.c"
    source.write_text(ADDSUB)
    flags = [f for f in FLAGS if f != "-shared"]
    cc = c_compiler()
    subprocess.run([cc, *flags, "-c", source, "-o", tmp_path / "exact.o"], check=True)
    assert _fused(tmp_path / "exact.o") == []
    if not _has_fma():
        pytest.skip("this processor has no FMA: the control cannot fuse")
    # the control: the same flags with contraction allowed fuse it, so objdump's text is read right
    subprocess.run([cc, *flags, "-ffp-contract=fast", "-c", source, "-o", tmp_path / "fused.o"], check=True)
    assert _fused(tmp_path / "fused.o")


def test_compiled_panda_filter_has_no_fused_instruction():
    """The generated code where it happened: the Panda's EKF and SMFC, as tarek run compiles them."""
    experiment = load_experiment(Path(__file__).parents[1] / "configs" / "panda_tarek.yaml", ["duration=0.01"])
    loop = ClosedLoop(experiment.pipeline, experiment.plant)
    assert _fused(Path(loop._lib._name)) == []
