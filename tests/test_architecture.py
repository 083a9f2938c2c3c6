"""The code's shape, checked: layers without cycles, modules and functions a reader can hold."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "fatigue_bench"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
#: a longer function states why in its docstring, with these words
LONG_BECAUSE = "Long because"


def _lint_imports() -> str:
    exe = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    return exe


def test_the_layers_import_downwards_only():
    r = subprocess.run(
        [_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 kept, 0 broken" in r.stdout


def _modules():
    return sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_module_reads_in_one_sitting(path):
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_MODULE_LINES, f"{path} is over {MAX_MODULE_LINES} lines"
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION_LINES:
                doc = ast.get_docstring(node) or ""
                assert LONG_BECAUSE in doc, (
                    f"{path.name}:{node.name} is {length} lines: split it, or say why in its "
                    f"docstring ('{LONG_BECAUSE} ...')"
                )


@pytest.mark.parametrize("command", ["run_cmd.py:run", "sweep_cmd.py:sweep"])
def test_the_main_commands_only_parse_call_and_exit(command):
    name, func = command.split(":")
    tree = ast.parse((PACKAGE / "cli" / name).read_text())
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == func)
    body = node.body[1:] if ast.get_docstring(node) else node.body
    lines = body[-1].end_lineno - body[0].lineno + 1
    assert lines < 40, f"{command}: {lines} lines of body"


#: the packages' budgets (issue: packages by what they hold)
MAX_PACKAGE_LINES = 2500
MAX_CAMPAIGN_LINES = 1600
#: the files of a run folder: only store/ names them (everyone else reads a RunRecord)
RUN_FILE_NAMES = ("manifest.json", "summary.json", "cycles.csv", "journal.bin", "cycles.parquet")
#: the layers below campaign/ (they take small configs, never the whole profile)
BELOW_CAMPAIGN = ("measure", "control", "fatigue", "references", "plant", "store", "spec")


def _package_lines(name: str) -> int:
    return sum(len(p.read_text().splitlines()) for p in (PACKAGE / name).rglob("*.py"))


def test_no_package_outgrows_its_room():
    sizes = {
        p.name: _package_lines(p.name) for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()
    }
    assert sizes["campaign"] <= MAX_CAMPAIGN_LINES, sizes
    over = {k: v for k, v in sizes.items() if v > MAX_PACKAGE_LINES}
    assert not over, over


def test_only_the_store_names_the_files_of_a_run_folder():
    named = []
    for path in _modules():
        if path.relative_to(PACKAGE).parts[0] == "store":
            continue
        text = path.read_text()
        named += [f"{path.relative_to(PACKAGE)}: {n}" for n in RUN_FILE_NAMES if n in text]
    assert not named, named


def _annotation_names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} | {
        n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)
    }


def test_no_signature_below_the_campaign_takes_a_profile():
    takes = []
    for layer in BELOW_CAMPAIGN:
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                args = node.args
                for a in [*args.posonlyargs, *args.args, *args.kwonlyargs]:
                    if a.annotation is not None and any(
                        "Profile" == n or n.endswith(" Profile") or n.startswith("Profile ")
                        for n in _annotation_names(a.annotation)
                    ):
                        takes.append(f"{path.relative_to(PACKAGE)}:{node.name}({a.arg})")
    assert not takes, takes


def _homes() -> list[tuple[str, str]]:
    """``(module path, name)`` of every home the architecture's equation table names."""
    import re

    text = (ROOT / "docs" / "architecture.md").read_text()
    table = text[text.index("## One home for each equation") :]
    out = []
    for line in table.splitlines():
        if not line.startswith("| ") or line.startswith(("| equation", "|---")):
            continue
        home = re.sub(r"\([^)]*\)", "", line.split("|")[2])
        module = None
        for item in re.findall(r"`([^`]+)`", home):
            if ".py:" in item:
                module, _, item = item.partition(":")
            assert module is not None, line
            out.append((module, item))
    return out


def _defined(tree: ast.Module, name: str) -> bool:
    cls, _, method = name.partition(".")
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == cls:
            if not method:
                return True
            return any(isinstance(n, ast.FunctionDef) and n.name == method for n in node.body)
    return False


def test_every_equation_has_the_one_home_the_architecture_names():
    homes = _homes()
    assert len(homes) >= 20
    top = {}
    for path in _modules():
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                top.setdefault(node.name, []).append(str(path.relative_to(PACKAGE)))
    for module, name in homes:
        tree = ast.parse((PACKAGE / module).read_text())
        assert _defined(tree, name), f"{module}:{name} is named a home but is not there"
        if "." not in name and name in top:
            assert top[name] == [module], f"{name} is defined in {top[name]}: one home"


LAB_STATS = """
import numpy as np
from fatigue_bench.spec.statistics import per_cycle


@per_cycle("pressure_ratio_max", "-", "Largest measured p_P / p_N of the cycle")
def pressure_ratio_max(signals, ref, m):
    return float(np.max(signals["p_p_meas_pa"] / signals["p_n_meas_pa"]))
"""
LAB_RIG = '''
from fatigue_bench.sim.simulated import SimulatedBench


class Rig(SimulatedBench):
    """A lab's bench (here the simulated plant under the lab's name)."""

    kind = "mylab"

    def __init__(self, profile, argument):
        super().__init__(profile)
        self.argument = argument
'''
LAB_ENTRY_POINTS = """[fatigue_bench.statistics]
pressure_ratio_max = mylab_ext.stats:pressure_ratio_max

[fatigue_bench.plants]
mylab = mylab_ext.rig:Rig
"""


@pytest.mark.slow
def test_a_statistic_and_a_bench_are_each_one_module_and_one_entry_point(tmp_path):
    """The worked examples of docs/architecture.md, installed as a lab's package would be:
    the new statistic is a column of every run, judged like the others; the new bench runs
    a campaign, journalled under its own name."""
    from .support.cli import cli

    pkg = tmp_path / "site" / "mylab_ext"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "stats.py").write_text(LAB_STATS)
    (pkg / "rig.py").write_text(LAB_RIG)
    info = tmp_path / "site" / "mylab_ext-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mylab-ext\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(LAB_ENTRY_POINTS)
    env = {"PYTHONPATH": str(tmp_path / "site")}
    profile = tmp_path / "lab.yaml"
    profile.write_text("extends: smoke\nacceptance:\n  pressure_ratio_max: {max: 1000}\n")
    r = cli("validate", str(profile), env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "run"
    r = cli("run", str(profile), "--cycles", "3", "--plant", "mylab:rig-3", "--no-report",
            "--quiet", "--out", str(out), env=env)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    from fatigue_bench.store.rundir import RunFolder

    run = RunFolder.open(out).read(finished=True)
    assert run.manifest.plant == "mylab:rig-3"
    ratio = run.table()["pressure_ratio_max"]
    assert len(ratio) == 3 and (ratio > 1.0).all() and ratio.notna().all()
    assert run.summary.acceptance["limits"]["pressure_ratio_max"]["judged_cycles"] == 3
    r = cli("validate", str(profile))  # without the package: an unknown statistic
    assert r.returncode == 2 and "pressure_ratio_max" in r.stdout + r.stderr
