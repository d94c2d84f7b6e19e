"""Peer NMPC controllers closed-loop on the crane's simulated plant (``python -m virhc bench --peers``).

acados (SQP-RTI and converged SQP) runs in its own venv (.venv-acados, tools/setup-acados-venv.sh)
as a subprocess speaking :mod:`virhc.host.peers.peer_protocol`; CasADi + IPOPT runs in process on the
firmware's own VI window (:mod:`virhc.host.peers.ipopt_peer`). docs/peers.md explains the choices.

Kept free of imports: ``acados_peer.py`` runs as a script in the other venv and imports its
sibling modules by file, never this package.
"""
