"""The user's workflows as a new user runs them: the README's code blocks as scripts, and
a real non-editable install used from a folder outside the repository."""
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README, re.S)


def _run_script(code, cwd, python=sys.executable, timeout=300, env=None):
    script = Path(cwd) / "use.py"
    script.write_text(code)
    return subprocess.run([python, str(script)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_readme_use_block_runs_as_a_script(tmp_path):
    """The "Use" block, unchanged, as `python use.py`: no __main__ guard, a local cluster
    (worker processes spawned), finishes and prints its table."""
    block = _python_blocks()[0]
    assert "adb.sweep(" in block and "__main__" not in block
    r = _run_script(block, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "locked by another sweep" not in r.stderr
    assert re.search(r"^b_a0\s", r.stdout, re.M), r.stdout       # the pull-off table
    assert (tmp_path / "sweep.nc").exists()
    # the standard case (b/a0 6.48, r 10) within the certified 0.1 % of its converged value
    # (docs/certification.md: 0.929990)
    row = re.search(r"^6\.48\s+(\S+)\s+(\S+)$", r.stdout, re.M)
    assert row, r.stdout
    assert abs(float(row.group(2)) / 0.929990 - 1) < 1e-3, row.group(0)


@pytest.mark.parametrize("i", range(1, len(_python_blocks())))
def test_every_other_readme_block_runs_as_a_script(tmp_path, i):
    """Each further block as `python use.py`: from a clone's root when it names a file of
    the repository (examples/...), else from a folder outside it."""
    block = _python_blocks()[i]
    env = dict(os.environ, MPLBACKEND="Agg", ADHESION_DB_STORE_DIR=str(tmp_path / "cache"))
    script = tmp_path / "use.py"
    script.write_text(block)
    cwd = REPO if "examples/" in block else tmp_path
    r = subprocess.run([sys.executable, str(script)], cwd=cwd, capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.strip(), "the block prints nothing"
    if 'geometry="axisymmetric"' in block:
        # the circular punch's standard case within the certified 0.1 % of its extrapolated
        # reference (docs/axisymmetric_reference.json: 0.895543)
        assert abs(float(r.stdout.split()[-1]) / 0.895543 - 1) < 1e-3, r.stdout


def _fresh_venv(tmp_path):
    """A new virtual environment whose third-party packages come from this one (a .pth
    line: no download), with adhesion_db installed non-editable from the repository."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    site = subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "parent_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    r = subprocess.run([py, "-m", "pip", "install", "--no-deps",
                        "--quiet", f"{REPO}[plot]"], capture_output=True, text=True,
                       timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    return venv


def test_installed_package_outside_the_repository(tmp_path):
    venv = _fresh_venv(tmp_path)
    py, exe = venv / "bin" / "python", venv / "bin" / "adhesion-db"
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("ADHESION_DB")}
    env.update(MPLBACKEND="Agg", ADHESION_DB_STORE_DIR=str(tmp_path / "cache"),
               PATH=f"{venv / 'bin'}:{env.get('PATH', '')}")

    def run(*cmd, timeout=300):
        r = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=timeout,
                           env=env)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-3000:])
        return r.stdout + r.stderr

    where = run(str(py), "-c", "import adhesion_db; print(adhesion_db.__file__)")
    assert str(venv) in where and str(REPO) not in where        # the installed copy
    # the README's first command (the install done above), then its study
    out = run(str(exe), "study", "demo", "--out", "demo_output")
    assert (work / "demo_output" / "demo.nc").exists() and "elastic_E0" in out
    # the "Use" block as a script
    block = _python_blocks()[0]
    r = _run_script(block, work, python=str(py), env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    # the shipped database travels with the package
    out = run(str(exe), "catalog")
    for name in ("thickness", "crack_speed", "history"):
        assert name in out
    # compare a material the shipped stores cover: nothing is computed
    out = run(str(exe), "compare", "--material", str(REPO / "examples" / "pdms_paper_punch.toml"))
    assert re.search(r"\b0 run", out) or "computed 0" in out, out[-2000:]
    assert not list((tmp_path / "cache").glob("*.nc"))
