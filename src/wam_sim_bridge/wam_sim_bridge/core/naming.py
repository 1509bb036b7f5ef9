"""A rollout worker's default namespace, unique per host and process (docs/scaling.md, "Naming").

Replicas of one container image share every setting, so a worker that was given no namespace
names itself from its hostname (a container's is its id) and process id. The result is a valid
ROS 2 namespace whatever the hostname holds: characters other than letters, digits and ``_``
become ``_``, and when that (or cutting it to 64 characters) changed the text a short checksum of the original keeps two
hostnames that differ only there apart.
"""

from __future__ import annotations

import re
import zlib

WORKERS_NAMESPACE = '/rollout_workers'
MAX_HOST_CHARACTERS = 64  # a hostname is at most 64 characters; more only lengthens every name


def worker_namespace(hostname: str, pid: int) -> str:
    """``/rollout_workers/w_<host>_<pid>``, a valid namespace for any hostname and pid >= 0."""
    if pid < 0:
        raise ValueError(f'a process id is >= 0, got {pid}')
    host = hostname[:MAX_HOST_CHARACTERS]
    clean = re.sub(r'_+', '_', re.sub(r'[^A-Za-z0-9_]', '_', host)).strip('_')
    if clean != hostname:
        clean = f'{clean}_{zlib.crc32(hostname.encode("utf-8", "surrogatepass")):08x}'.lstrip('_')
    # The leading "w_" keeps a token from starting with a digit (a container id may), which ROS forbids.
    return f'{WORKERS_NAMESPACE}/w_{clean}_{int(pid)}'
