"""The wheel carries the shipped models: built, installed outside the checkout, used by name.

Builds without network (no build isolation: the running environment's setuptools) and
installs the wheel alone into a fresh venv that sees the running environment's dependencies
through a path entry. Skipped when the wheel cannot be built here (``-m "not wheel"`` skips it
on purpose).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from conftest import REPO_ROOT

pytestmark = pytest.mark.wheel

SOURCES = ("pyproject.toml", "README.md", "mmm_toolkit")
PIP = (sys.executable, "-m", "pip")
#: Offline: nothing is fetched from an index.
OFFLINE = ("--no-deps", "--no-index", "-q")


def _run(command: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def _clean_env() -> dict[str, str]:
    """The environment without anything that would put the checkout on the path."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


def _build_wheel(tmp_path: Path, env: dict[str, str]) -> Path:
    source = tmp_path / "src"
    source.mkdir()
    for name in SOURCES:
        origin = REPO_ROOT / name
        if origin.is_dir():
            shutil.copytree(origin, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(origin, source / name)
    dist = tmp_path / "dist"
    build = _run(
        [*PIP, "wheel", str(source), *OFFLINE, "--no-build-isolation", "-w", str(dist)],
        tmp_path,
        env,
    )
    wheels = list(dist.glob("mmm_toolkit-*.whl"))
    if build.returncode != 0 or not wheels:
        last = (build.stderr.strip().splitlines() or ["no output"])[-1]
        pytest.skip(f"cannot build the wheel here: {last}")
    return wheels[0]


def _fresh_venv(tmp_path: Path, wheel: Path, env: dict[str, str]) -> Path:
    """A venv holding only the wheel; the dependencies come from this environment's packages."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    install = _run(
        [*PIP, "--python", str(python), "install", *OFFLINE, str(wheel)],
        tmp_path,
        env,
    )
    assert install.returncode == 0, install.stderr
    site = _run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path, env
    )
    # A plain path line: the shared packages' own .pth files (such as the checkout's editable
    # install) are not run, so the only mmm_toolkit is the wheel's.
    dependencies = sysconfig.get_path("purelib")
    (Path(site.stdout.strip()) / "dependencies.pth").write_text(dependencies + "\n")
    return venv


def test_installed_wheel_runs_shipped_models_by_name(tmp_path: Path) -> None:
    env = _clean_env()
    wheel = _build_wheel(tmp_path, env)
    venv = _fresh_venv(tmp_path, wheel, env)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    python = str(venv / "bin" / "python")
    where = _run([python, "-c", "import mmm_toolkit; print(mmm_toolkit.__file__)"], elsewhere, env)
    assert Path(where.stdout.strip()).is_relative_to(venv), where.stdout + where.stderr
    mmm = str(venv / "bin" / "mmm")
    validate = _run([mmm, "validate", "chess_nao", "--variant", "simplified"], elsewhere, env)
    assert validate.returncode == 0, validate.stderr
    assert validate.stdout.strip().endswith("chess_nao (variants: simplified): valid")
    listing = _run([mmm, "models"], elsewhere, env)
    assert listing.returncode == 0, listing.stderr
    assert listing.stdout.startswith("chess_nao: ")
    assert "simplified" in listing.stdout
    # The chess commands come from the wheel's entry points (the core does not import them).
    chess = _run([mmm, "chess", "import-study", "--help"], elsewhere, env)
    assert chess.returncode == 0, chess.stderr
    unknown = _run([mmm, "validate", "no_such_model"], elsewhere, env)
    assert unknown.returncode == 2
    assert "shipped models: chess_nao" in unknown.stdout
