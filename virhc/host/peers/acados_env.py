"""Where .venv-acados is and how to start the acados peer in it (runs in the project's venv).

The venv is made by tools/setup-acados-venv.sh (the pinned version is in that script only).
Its acados needs three variables, set here for the subprocess alone, never for the bench:
ACADOS_SOURCE_DIR (install tree: headers, libraries, the bundled t_renderer, so the template
renderer is never downloaded), ACADOS_PYTHON_INTERFACE_PATH (the templates) and
LD_LIBRARY_PATH (libacados, hpipm, blasfeo).
"""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

from ...paths import SOURCE_ROOT, WORK_ROOT as ROOT
SETUP = SOURCE_ROOT / "tools" / "setup-acados-venv.sh"
PEER = Path(__file__).resolve().parent / "acados_peer.py"


def venv_dir() -> Path:
    return Path(os.environ.get("VIRHC_ACADOS_VENV", ROOT / ".venv-acados"))


def pinned_version() -> str:
    m = re.search(r'ACADOS_PKG="([^"]+)"', SETUP.read_text())
    return m.group(1) if m else "comma-deps-acados"


def how_to_create() -> str:
    return (f"acados peers skipped: no {venv_dir()} with {pinned_version()}; create it with "
            f"`{SETUP.relative_to(SOURCE_ROOT)}` (PyPI only, about 10 s here), then run the bench again")


def site_packages() -> Path | None:
    """The venv's site-packages holding acados/, or None when the venv is missing or incomplete."""
    py = venv_dir() / "bin" / "python"
    if not py.is_file():
        return None
    for sp in sorted((venv_dir() / "lib").glob("python3*/site-packages")):
        if (sp / "acados" / "acados_template" / "__init__.py").is_file() and (sp / "acados" / "install").is_dir():
            return sp
    return None


def available() -> bool:
    return site_packages() is not None


def peer_command() -> tuple[list[str], dict]:
    """(argv, env) of the acados peer process."""
    sp = site_packages()
    if sp is None:
        raise RuntimeError(how_to_create())
    install = sp / "acados" / "install"
    env = dict(os.environ)
    for var in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"):  # nothing of the project's venv leaks in
        env.pop(var, None)
    env.update(ACADOS_SOURCE_DIR=str(install), ACADOS_PYTHON_INTERFACE_PATH=str(sp / "acados" / "acados_template"),
               LD_LIBRARY_PATH=os.pathsep.join(p for p in (str(install / "lib"), os.environ.get("LD_LIBRARY_PATH"))
                                               if p),
               PYTHONPATH=str(sp / "acados"))  # `import acados_template`: the wheel nests it in acados/
    return [str(venv_dir() / "bin" / "python"), str(PEER)], env


def check() -> str:
    """The venv's acados version line, or raise (used by the tests and --help texts)."""
    argv, env = peer_command()
    out = subprocess.run([argv[0], "-c", "import acados_template, importlib.metadata as m; "
                          "print(m.version('comma-deps-acados'))"], env=env, capture_output=True, text=True, timeout=60)
    if out.returncode:
        raise RuntimeError(f"{venv_dir()} does not import acados_template: {out.stderr[-500:]}")
    return out.stdout.strip()
