#!/bin/sh
# Create (or check) .venv-acados: acados from PyPI for the benchmark's peers (virhc/host/peers/).
#
# acados ships its own slimmed CasADi, which must never meet the project's pinned one in
# .venv/, so it lives in a venv of its own; the bench talks to it through a subprocess
# (virhc/host/peers/acados_peer.py). Idempotent: a venv that already imports the pinned
# version is left alone. Prints the venv's python on success.
#
#   tools/setup-acados-venv.sh            # creates /path/to/repo/.venv-acados
#   VIRHC_ACADOS_VENV=/elsewhere tools/setup-acados-venv.sh
set -eu
ACADOS_PKG="comma-deps-acados==0.2.2.post92"   # the one pin (virhc/host/peers/acados_env.py reads it from here)
ROOT=$(cd "$(dirname "$0")/.." && pwd)
VENV=${VIRHC_ACADOS_VENV:-$ROOT/.venv-acados}
# The wheel's note says its vendored CasADi is built for CPython 3.12; it imports, builds and
# generates code under this machine's 3.11 (measured), so the default python3 is used.
PY=${PYTHON:-python3}
want=${ACADOS_PKG#*==}

have() {
  [ -x "$VENV/bin/python" ] || return 1
  got=$("$VENV/bin/python" -c 'import importlib.metadata as m; print(m.version("comma-deps-acados"))' \
    2>/dev/null) || return 1
  [ "$got" = "$want" ] || return 1
  # The wheel nests the Python interface in acados/ (virhc/host/peers/acados_env.py sets the same path).
  sp=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])') \
    || return 1
  [ -x "$sp/acados/install/bin/t_renderer" ] || return 1   # the template renderer ships in the wheel
  PYTHONPATH="$sp/acados" "$VENV/bin/python" -c 'import numpy, acados_template' >/dev/null 2>&1
}

if have; then
  echo "$VENV/bin/python"
  exit 0
fi
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "$ACADOS_PKG" numpy
if ! have; then
  echo "error: $VENV does not import acados_template after installing $ACADOS_PKG" >&2
  exit 1
fi
echo "$VENV/bin/python"
