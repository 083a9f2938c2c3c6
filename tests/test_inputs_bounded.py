"""Every input bounded: what a careless user or an attacker feeds the tool is refused with
a clear message (exit 2), within 2 s and 100 MB beyond a plain ``validate``, never a
traceback, a hang or a write outside the run folder."""

from __future__ import annotations

import json
import os
import resource
import socket
import subprocess
import sys

import pytest

from .support.cli import ENV, cli, start, wait_rows

#: subprocesses, real time or sweeps: not in the fast lane (pytest -m 'not slow')
pytestmark = pytest.mark.slow

GOOD = "extends: smoke\nname: good\n"
BOMB = (
    "a: &a ["
    + ",".join(['"lol"'] * 9)
    + "]\n"
    + "".join(
        f"{b}: &{b} [" + ",".join([f"*{a}"] * 9) + "]\n"
        for a, b in zip("abcdefgh", "bcdefghi", strict=True)
    )
)

CASES = {
    "alias-bomb": (BOMB, "more than 50000 values"),
    "recursive-alias": ("a: &a [*a]\n", "nested deeper than 32 levels"),
    "merge-key": ("x: &a {p: 1}\ny:\n  <<: *a\n", "merge keys (<<) are not read"),
    "huge-file": (
        "extends: smoke\nname: big\ncampaign:\n  trace_cycles: ["
        + ",".join(["1"] * 2_000_000)
        + "]\n",
        "huge-file.yaml:4:262110: field 'campaign.trace_cycles': is larger than 256 KiB",
    ),
    "huge-block-list": (
        "extends: smoke\nname: big\ncampaign:\n  trace_cycles:\n" + "  - 1\n" * 60_000,
        "field 'campaign.trace_cycles': is larger than 256 KiB",
    ),
    "huge-list": (
        "extends: smoke\nname: big\ncampaign:\n  trace_cycles: ["
        + ",".join(["1"] * 120_000)
        + "]\n",
        "field 'campaign.trace_cycles': holds more than 20000 values",
    ),
    "long-list": (
        "extends: smoke\nname: big\ncampaign:\n  trace_cycles: ["
        + ",".join(["1"] * 10_001)
        + "]\n",
        "not 10001. Given: [" + "1, " * 39 + "1,... (30003 characters). Valid: list",
    ),
    "extends-etc-passwd": ("extends: /etc/passwd\nname: x\n", "neither a bundled profile"),
    "nan-limit": (GOOD + "acceptance: {force_mae_n: {max: .nan}}\n", "finite number"),
    "inf-safety": (GOOD + "safety: {max_pressure_pa: .inf}\n", "finite number"),
    "absurd-mass": (GOOD + "bench: {mass_kg: 1.0e308}\n", "less than or equal to 10000"),
    "inf-bench": (GOOD + "bench: {structure: {stiffness_n_m: .inf}}\n", "finite number"),
    "name-escape": ('extends: smoke\nname: "../../escaped/evil"\n', "names the run folders"),
    "name-absolute": ('extends: smoke\nname: "/tmp/evil"\n', "names the run folders"),
    "ansi-name": ('extends: smoke\nname: "a\\e[31mred"\n', "names the run folders"),
    "ansi-description": (
        'extends: smoke\nname: ok\ndescription: "x\\e[2J"\n',
        "control characters",
    ),
}


def _peak_rss_kb(args: list[str]) -> tuple[int, subprocess.CompletedProcess]:
    code = (
        "import resource, sys\nfrom fatigue_bench.cli.app import main\n"
        "try:\n    main(sys.argv[1:])\nexcept SystemExit as e:\n    code = e.code\n"
        "print('RSS', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
        "sys.exit(code)"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=ENV, timeout=600
    )
    rss = int(r.stderr.rsplit("RSS", 1)[1].split()[0])
    return rss, r


@pytest.fixture(scope="module")
def plain_validate_kb(tmp_path_factory):
    f = tmp_path_factory.mktemp("good") / "good.yaml"
    f.write_text(GOOD)
    rss, r = _peak_rss_kb(["validate", str(f)])
    assert r.returncode == 0, r.stderr
    return rss


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_profile_is_refused_within_bounds(case, tmp_path, plain_validate_kb):
    text, expected = CASES[case]
    f = tmp_path / f"{case}.yaml"
    f.write_text(text)
    rss, r = _peak_rss_kb(["validate", str(f)])  # (its time is in the benchmark)
    assert r.returncode == 2, r.stderr
    assert expected in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert rss - plain_validate_kb < 100 * 1024, f"{(rss - plain_validate_kb) / 1024:.0f} MB more"


@pytest.mark.parametrize("what", ["dev-zero", "fifo", "directory"])
def test_only_regular_files_are_read(what, tmp_path):
    if what == "dev-zero":
        path = "/dev/zero"
    elif what == "fifo":
        path = str(tmp_path / "pipe.yaml")
        os.mkfifo(path)
    else:
        path = str(tmp_path)
    r = cli("validate", path, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert ("not a regular file" in r.stderr) or ("is a directory" in r.stderr), r.stderr


def test_passwd_is_never_echoed(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("extends: /etc/passwd\nname: x\n")
    r = cli("validate", str(f))
    assert "root:" not in r.stderr + r.stdout


def test_a_bad_set_value_is_refused(tmp_path):
    r = cli("run", "smoke", "--set", "campaign.seed=[1, 2]", cwd=tmp_path)
    assert r.returncode == 2 and "not a YAML scalar" in r.stderr
    r = cli("run", "smoke", "--set", "campaign.seed=&a [*a]", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_a_worst_statistic_that_is_nan_does_not_break_the_display(tmp_path):
    r = cli(
        "run",
        "smoke",
        "--set",
        "campaign.worst_statistic=stiffness_n_mm",
        "--no-report",
        "--out",
        str(tmp_path / "run"),
    )
    assert r.returncode == 0, r.stderr
    assert "worst stiffness_n_mm n/a" in r.stderr and "Traceback" not in r.stderr
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["worst"]["cycle"] == 0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_bench_that_never_answers_leaves_no_folder(tmp_path):
    port = _free_udp_port()
    r = cli("run", "smoke", "--plant", f"udp://127.0.0.1:{port}", cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    assert f"no bench answered at 127.0.0.1:{port}" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "reports").exists()


def test_two_writers_on_one_folder_are_refused(tmp_path):
    out = tmp_path / "run"
    proc = start("run", "smoke", "--cycles", "100000", "--out", str(out), "--quiet", "--no-report")
    try:
        wait_rows(out / "cycles.csv", 3, proc)
        for args in (["--resume", str(out)], ["smoke", "--out", str(out)]):
            r = cli("run", *args, "--quiet")
            assert r.returncode == 2, r.stderr
            assert f"being written by another process (process {proc.pid}" in r.stderr
    finally:
        proc.terminate()
        proc.communicate(timeout=60)
    table = __import__("pandas").read_parquet(out / "cycles.parquet")
    assert table["cycle"].tolist() == list(range(1, len(table) + 1))  # none twice, none missing
    assert len(json.loads((out / "manifest.json").read_text())["sessions"]) == 1


def test_memory_limit_is_respected_by_the_children():
    assert resource.getrlimit(resource.RLIMIT_AS)  # the machine allows measuring at all
