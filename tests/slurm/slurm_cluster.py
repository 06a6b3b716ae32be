"""A throw-away single-node SLURM cluster: munged + slurmctld + slurmd, started by hand.

Used by the session-scoped fixture in ``tests/test_slurm.py`` and, for a manual
try-out, from the command line::

    python tests/slurm/slurm_cluster.py start /tmp/medirl-slurm   # prints the SLURM_CONF to export
    python tests/slurm/slurm_cluster.py stop  /tmp/medirl-slurm

Why by hand: CI containers have no systemd, Debian's packaged units are not
running, and the test must not depend on (or disturb) a system-wide cluster. So
every file the daemons need — munge key and socket, ``slurm.conf``, state, spool,
pid and log files — lives under one folder, the ports are picked free at start,
and the daemons are stopped by the process ids this module recorded, never by
name.

Pitfalls this handles (each cost a failed start when missing):

* The node name must be what slurmd calls itself, and a container's hostname may
  not resolve: slurmd is started with ``-N <short hostname>`` and both the
  controller and the node are addressed as ``127.0.0.1``.
* munged refuses a key file readable by others (the key is written 0600) and a
  socket below a folder that not everyone may search, such as pytest's private
  ``tmp_path`` base: the cluster folder and its ``munge/`` are made 0755.
* Clients (sbatch, squeue, and the ``srun`` that the Snakemake plugin calls inside
  each job) find this cluster only through ``SLURM_CONF``; :meth:`env` sets it and
  sbatch's default ``--export=ALL`` carries it into the jobs.
* snakemake-executor-plugin-slurm-jobstep 0.6.1 (what plugin 2.8.0 installs)
  strips every ``SLURM_*`` variable but the job ids before its nested ``srun``,
  ``SLURM_CONF`` included, so that ``srun`` falls back to ``/etc/slurm/slurm.conf``
  and DNS SRV records and fails ("Could not establish a configuration source").
  A site whose slurm.conf is in the default place never notices; this cluster
  puts a two-line ``srun`` wrapper that re-exports ``SLURM_CONF`` first on the
  ``PATH`` that :meth:`env` hands to Snakemake (and sbatch hands to the jobs).
* The hardware line is taken verbatim from ``slurmd -C`` so slurmd never drains
  the node for "Low RealMemory" or a core-count mismatch.
"""

from __future__ import annotations

import getpass
import json
import os
import re
import signal
import socket
import string
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

#: Daemons and client commands the cluster and the tests need.
REQUIRED_BINARIES = (
    "munged",
    "munge",
    "unmunge",
    "slurmctld",
    "slurmd",
    "sbatch",
    "sinfo",
    "squeue",
    "scontrol",
    "scancel",
    "srun",
)

TEMPLATE = Path(__file__).with_name("slurm.conf.in")

#: Unix socket paths longer than this fail to bind (sun_path is 108 bytes).
_MAX_SOCKET_PATH = 100

#: Start order; :meth:`LocalSlurmCluster.stop` stops them in reverse.
_DAEMONS = ("munged", "slurmctld", "slurmd")


def _find(name: str) -> str | None:
    """Path of executable ``name`` on ``PATH`` or in the sbin folders (daemons live there)."""
    for d in os.environ.get("PATH", "").split(os.pathsep) + ["/usr/sbin", "/sbin"]:
        if d and Path(d, name).is_file():
            return str(Path(d, name))
    return None


def _which(name: str) -> str:
    path = _find(name)
    if path is None:
        raise FileNotFoundError(f"{name} not found on PATH (install slurm-wlm and munge: .ci/slurm_setup.sh)")
    return path


def missing_binaries() -> list[str]:
    """Names from :data:`REQUIRED_BINARIES` that are not installed."""
    return [name for name in REQUIRED_BINARIES if _find(name) is None]


def _free_port() -> int:
    """A TCP port that was free a moment ago (the kernel picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pid_is(pid: int, daemon: str) -> bool:
    """True when ``pid`` is alive and still is ``daemon`` (guards against pid reuse)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    argv0 = cmdline.split(b"\0", 1)[0].decode(errors="replace")
    return Path(argv0).name == daemon


def node_line(node: str) -> str:
    """This machine's hardware as a ``NodeName=`` line, from ``slurmd -C``, renamed to ``node``."""
    out = subprocess.run(
        [_which("slurmd"), "-C"], check=True, capture_output=True, text=True, timeout=30
    ).stdout
    first = out.splitlines()[0] if out else ""
    if not first.startswith("NodeName="):
        raise RuntimeError(f"unexpected `slurmd -C` output: {out!r}")
    return re.sub(r"^NodeName=\S+", f"NodeName={node}", first)


@dataclass
class LocalSlurmCluster:
    """A running single-node cluster rooted at ``root``; create it with :meth:`start`."""

    root: Path
    """Folder holding slurm.conf, munge key/socket, state, spool, pid and log files."""
    node: str
    """Node (and controller) name: this machine's short hostname."""
    pids: dict[str, int]
    """Process id of each daemon this object started, by daemon name."""
    _procs: dict[str, subprocess.Popen] = field(default_factory=dict, repr=False)

    @property
    def conf(self) -> Path:
        """The generated slurm.conf (what ``SLURM_CONF`` must point at)."""
        return self.root / "slurm.conf"

    def env(self, base: dict[str, str] | None = None) -> dict[str, str]:
        """Environment for client commands: ``base`` (default ``os.environ``) plus ``SLURM_CONF``.

        Variables of an enclosing SLURM job (``SLURM_JOB_ID`` ...) are dropped so the
        clients talk to this cluster, not the one the caller might be running in.
        """
        env = {k: v for k, v in (os.environ if base is None else base).items() if not k.startswith("SLURM_")}
        env["SLURM_CONF"] = str(self.conf)
        env["PATH"] = str(self.root / "bin") + os.pathsep + env.get("PATH", "")
        return env

    def run(self, *argv: str, timeout: float = 60, check: bool = True) -> subprocess.CompletedProcess:
        """Run a SLURM client command against this cluster, capturing text output."""
        return subprocess.run(
            list(argv), env=self.env(), capture_output=True, text=True, timeout=timeout, check=check
        )

    def log_tail(self, lines: int = 30) -> str:
        """Last ``lines`` lines of every daemon log, for failure messages."""
        parts = []
        for log in sorted((self.root / "log").glob("*.log")):
            text = log.read_text(errors="replace").splitlines()[-lines:]
            parts.append(f"--- {log.name} ---\n" + "\n".join(text))
        return "\n".join(parts)

    # -- start -----------------------------------------------------------------

    @classmethod
    def start(cls, root: Path, timeout: float = 60.0, detach: bool = False) -> "LocalSlurmCluster":
        """Write the config under ``root``, start the three daemons, wait until the node is idle.

        ``detach`` starts the daemons in their own session (for the command-line
        use, where this process exits); otherwise they stay children of this
        process and are reaped by :meth:`stop`. On any failure the daemons already
        started are stopped before the error propagates.
        """
        root = Path(root).resolve()
        for sub in ("munge", "state", "spool", "run", "log", "bin"):
            (root / sub).mkdir(parents=True, exist_ok=True)
        # munged insists that every folder above its socket is searchable by all
        # (so a pytest tmp_path under a 0700 folder cannot host it) and that no
        # folder on the way to its key or log is writable by others.
        os.chmod(root, 0o755)
        os.chmod(root / "munge", 0o755)
        munge_socket = root / "munge" / "munge.socket"
        if len(str(munge_socket)) > _MAX_SOCKET_PATH:
            raise ValueError(f"cluster folder {root} is too deep for a unix socket path; use a shorter one")

        node = socket.gethostname().split(".")[0]
        cluster = cls(root=root, node=node, pids={})
        try:
            cluster._start_munged(munge_socket, detach)
            cluster._write_conf(munge_socket)
            cluster._write_srun_wrapper()
            conf = str(cluster.conf)
            # -D: stay in the foreground so the pid we hold is the daemon's;
            # -i: ignore (absent) saved state on this fresh StateSaveLocation.
            cluster._spawn("slurmctld", [_which("slurmctld"), "-D", "-i", "-f", conf], detach)
            cluster._spawn("slurmd", [_which("slurmd"), "-D", "-N", node, "-f", conf], detach)
            cluster._wait_idle(timeout)
        except BaseException:
            cluster.stop()
            raise
        cluster._save_pids()
        return cluster

    def _spawn(self, daemon: str, argv: list[str], detach: bool) -> None:
        out = open(self.root / "log" / f"{daemon}.stdout", "ab")
        proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=self.env(),
            cwd=self.root,
            start_new_session=detach,
        )
        out.close()
        self._procs[daemon] = proc
        self.pids[daemon] = proc.pid

    def _start_munged(self, munge_socket: Path, detach: bool) -> None:
        key = self.root / "munge" / "munge.key"
        if not key.exists():
            fd = os.open(key, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "wb") as f:
                f.write(os.urandom(1024))
        munge_dir = self.root / "munge"
        self._spawn(
            "munged",
            [
                _which("munged"),
                "--foreground",
                f"--key-file={key}",
                f"--socket={munge_socket}",
                f"--pid-file={munge_dir / 'munged.pid'}",
                f"--seed-file={munge_dir / 'munged.seed'}",
                f"--log-file={self.root / 'log' / 'munged.log'}",
            ],
            detach,
        )
        # Ready when a credential round-trips through the socket.
        deadline = time.monotonic() + 20
        while True:
            self._check_alive()
            if munge_socket.exists():
                enc = subprocess.run(
                    [_which("munge"), "-n", f"--socket={munge_socket}"], capture_output=True, timeout=10
                )
                if enc.returncode == 0:
                    dec = subprocess.run(
                        [_which("unmunge"), f"--socket={munge_socket}"],
                        input=enc.stdout,
                        capture_output=True,
                        timeout=10,
                    )
                    if dec.returncode == 0:
                        return
            if time.monotonic() > deadline:
                raise RuntimeError("munged did not answer within 20 s\n" + self.log_tail())
            time.sleep(0.2)

    def _write_conf(self, munge_socket: Path) -> None:
        text = string.Template(TEMPLATE.read_text()).substitute(
            node=self.node,
            addr="127.0.0.1",
            ctld_port=_free_port(),
            slurmd_port=_free_port(),
            user=getpass.getuser(),
            munge_socket=munge_socket,
            root=self.root,
            node_line=node_line(self.node),
        )
        self.conf.write_text(text)

    def _write_srun_wrapper(self) -> None:
        """``bin/srun``: the real srun with ``SLURM_CONF`` restored (see the module docstring)."""
        wrapper = self.root / "bin" / "srun"
        wrapper.write_text(
            "#!/bin/sh\n"
            "# Restore what snakemake-executor-plugin-slurm-jobstep strips from the environment.\n"
            f'SLURM_CONF="{self.conf}" exec {_which("srun")} "$@"\n'
        )
        wrapper.chmod(0o755)

    def _check_alive(self) -> None:
        for daemon, proc in self._procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f"{daemon} exited with status {proc.returncode}\n" + self.log_tail())

    def _wait_idle(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        state = ""
        while time.monotonic() < deadline:
            self._check_alive()
            res = self.run("sinfo", "--noheader", "--nodes", self.node, "--format=%T", check=False, timeout=15)
            state = res.stdout.strip()
            if res.returncode == 0 and state == "idle":
                return
            time.sleep(0.5)
        raise RuntimeError(f"node {self.node} not idle after {timeout:.0f} s (sinfo: {state!r})\n" + self.log_tail())

    def _save_pids(self) -> None:
        (self.root / "run" / "daemons.json").write_text(json.dumps({"node": self.node, "pids": self.pids}))

    # -- stop ------------------------------------------------------------------

    def stop(self, grace: float = 10.0) -> None:
        """Cancel remaining jobs, then stop each daemon this object started, by pid.

        SIGTERM first, SIGKILL after ``grace`` seconds. Safe to call twice and
        after a failed start.
        """
        if self.pids.get("slurmctld") and pid_is(self.pids["slurmctld"], "slurmctld"):
            # Leftover jobs (a failed test) must not keep slurmstepd processes alive.
            self.run("scancel", "--full", f"--user={getpass.getuser()}", check=False, timeout=15)
        for daemon in reversed(_DAEMONS):
            pid = self.pids.pop(daemon, None)
            if pid is None:
                continue
            proc = self._procs.pop(daemon, None)
            if pid_is(pid, daemon):
                _signal(pid, signal.SIGTERM)
            if not _wait_gone(pid, daemon, proc, grace):
                _signal(pid, signal.SIGKILL)
                _wait_gone(pid, daemon, proc, grace)
        pid_file = self.root / "run" / "daemons.json"
        if pid_file.exists():
            pid_file.unlink()

    @classmethod
    def attach(cls, root: Path) -> "LocalSlurmCluster":
        """The cluster that :meth:`start` (``detach=True``) left running under ``root``."""
        root = Path(root).resolve()
        saved = json.loads((root / "run" / "daemons.json").read_text())
        return cls(root=root, node=saved["node"], pids={k: int(v) for k, v in saved["pids"].items()})


def _signal(pid: int, sig: int) -> None:
    """Send ``sig`` to ``pid``; a process that exited meanwhile is not an error."""
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _wait_gone(pid: int, daemon: str, proc: subprocess.Popen | None, timeout: float) -> bool:
    """Wait until ``pid`` exited (reaping it when it is our child); True when it did."""
    if proc is not None:
        try:
            proc.wait(timeout=timeout)
            return True
        except subprocess.TimeoutExpired:
            return False
    deadline = time.monotonic() + timeout
    while pid_is(pid, daemon):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def main(argv: list[str]) -> int:
    """``start DIR`` / ``stop DIR`` from the command line."""
    if len(argv) != 2 or argv[0] not in ("start", "stop"):
        print("usage: slurm_cluster.py {start|stop} DIR", file=sys.stderr)
        return 2
    action, root = argv
    if action == "start":
        missing = missing_binaries()
        if missing:
            print(f"missing: {', '.join(missing)} (run .ci/slurm_setup.sh)", file=sys.stderr)
            return 1
        cluster = LocalSlurmCluster.start(Path(root), detach=True)
        print(f"export SLURM_CONF={cluster.conf}")
    else:
        LocalSlurmCluster.attach(Path(root)).stop()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
