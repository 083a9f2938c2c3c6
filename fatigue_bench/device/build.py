"""Build the reference device (``device/``) with the system's C compiler.

``make -C device`` is how a user builds it; the tests and the benchmark build it here,
with the same flags (``-std=c99 -ffp-contract=off``: the step's operations in the Python
order), into ``device/build/<target>-<variant>-<hash of the sources>/``, so that an edit
of a source builds again and a build is never stale. Where there is no compiler, no
OpenSSL headers or no sanitizer runtime, :func:`unavailable` says why (the tests skip
with that reason).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

#: the C sources, which ship with the repository (not with the wheel)
ROOT = Path(__file__).resolve().parents[2] / "device"
SRC = ROOT / "src"
FLAGS = ["-std=c99", "-O2", "-g", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
         "-ffp-contract=off", "-fno-fast-math"]  # fmt: skip
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined",
            "-fno-omit-frame-pointer"]  # fmt: skip
TARGETS = {
    "fbdevice": ["fb_main.c", "fb_device.c", "fb_step.c", "fb_wire.c", "fb_clock_posix.c",
                 "fb_hal_sim.c"],
    "fb_vectors": ["fb_vectors.c", "fb_step.c", "fb_wire.c"],
}  # fmt: skip
LIBS = ["-lcrypto", "-lm"]


class BuildError(RuntimeError):
    """The compiler refused the sources (its messages in the text)."""


def compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc"))


def _digest(files: list[Path], args: list[str]) -> str:
    h = hashlib.sha256(" ".join(args).encode())
    for f in sorted(files):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()[:12]


def build(target: str = "fbdevice", sanitize: bool = False, defines: tuple[str, ...] = ()) -> Path:
    """The path of ``target`` built (again only when its sources or flags changed);
    BuildError with the compiler's messages when it fails."""
    cc = compiler()
    if cc is None:
        raise BuildError("no C compiler (cc) on this machine")
    sources = [SRC / name for name in TARGETS[target]]
    args = FLAGS + (SANITIZE if sanitize else []) + [f"-D{d}" for d in defines]
    variant = ("asan" if sanitize else "plain") + "".join(f"-{d.lower()}" for d in defines)
    out = ROOT / "build" / f"{target}-{variant}-{_digest(sources + list(SRC.glob('*.h')), args)}"
    exe = out / target
    if exe.exists():
        return exe
    out.mkdir(parents=True, exist_ok=True)
    cmd = [cc, *args, "-o", str(exe.with_suffix(".tmp")), *map(str, sources), *LIBS]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise BuildError(f"{' '.join(cmd)}\n{r.stderr.strip()}")
    exe.with_suffix(".tmp").replace(exe)
    return exe


def unavailable(sanitize: bool = False) -> str:
    """Why the device cannot be built here ('' when it can): no sources, no compiler, or
    the compiler's first complaint (no OpenSSL headers, no sanitizer runtime)."""
    if not SRC.is_dir():
        return f"the device's C sources are not here ({SRC}): they ship with the repository"
    if compiler() is None:
        return "no C compiler (cc) on this machine: the C device cannot be built"
    try:
        build("fb_vectors", sanitize)
    except BuildError as exc:
        first = next((line for line in str(exc).splitlines()[1:] if "error" in line), str(exc))
        return f"the C device does not build here: {first.strip()}"
    return ""
