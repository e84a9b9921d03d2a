"""The distribution: ``python -m build`` makes an sdist and a wheel that carry the thesis arms'
URDFs and READMEs, and the wheel, installed into a fresh venv, runs from outside the source tree.

The install resolves the dependencies from the package index (pip's cache makes it about a
minute); the commands run in a temporary folder, with the source tree nowhere on the path.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import venv
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

pytestmark = pytest.mark.network  # the install resolves the dependencies from the index

ROOT = Path(__file__).resolve().parent.parent
ARMS = ("planar_2link", "crs_3dof")
DATA = [f"robots/{arm}/{arm}.urdf" for arm in ARMS] + [f"robots/{arm}/README.md" for arm in ARMS]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )
    return out


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.mark.slow
def test_the_sdist_and_the_wheel_carry_the_thesis_arms(built):
    version = metadata.version("armguard")
    (wheel,) = built.glob(f"armguard-{version}-py3-none-any.whl")
    (sdist,) = built.glob(f"armguard-{version}.tar.gz")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert set(DATA) <= names, set(DATA) - names
    entry = zipfile.ZipFile(wheel).read(f"armguard-{version}.dist-info/entry_points.txt")
    assert b"armguard = controllers.cli:main" in entry
    inside = {n.split("/", 1)[1] for n in tarfile.open(sdist).getnames() if "/" in n}
    assert set(DATA) <= inside and "README.md" in inside


@pytest.mark.slow
def test_the_wheel_installs_into_a_fresh_venv_and_runs(built, tmp_path):
    (wheel,) = built.glob("armguard-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bin_dir = env_dir / "bin"
    pip = [str(bin_dir / "python"), "-m", "pip", "install", "--quiet"]
    subprocess.run([*pip, "--disable-pip-version-check", str(wheel)], check=True, env=_clean_env())
    work = tmp_path / "elsewhere"
    work.mkdir()

    def armguard(*args: str) -> str:
        done = subprocess.run(
            [str(bin_dir / "armguard"), *args],
            cwd=work,
            env=_clean_env(),
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr
        return done.stdout

    assert armguard("--version").strip() == f"armguard {metadata.version('armguard')}"
    assert "all quantities agree" in armguard("check")
    armguard("run", "fig4_8", "--method", "reactive", "--no-plot", "--no-progress")
    metrics = json.loads((work / "out" / "fig4_8" / "metrics.json").read_text())["metrics"]
    assert metrics["max_penetration"] <= 5e-5 and metrics["max_deviation"] < 0.05  # m
    where = subprocess.run(
        [str(bin_dir / "python"), "-c", "import robots; print(robots.__file__)"],
        cwd=work,
        env=_clean_env(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert str(env_dir) in where and str(ROOT) not in where  # the wheel's, not the tree's
