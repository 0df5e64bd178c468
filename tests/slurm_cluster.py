"""A real single-node SLURM cluster on localhost, for tests: munged, slurmctld and slurmd from the
Debian packages (`.ci/slurm-setup` installs them), every file in one temporary directory.

Nothing system-wide is touched or assumed: the generated slurm.conf lives in the cluster's
directory and is found through ``SLURM_CONF``; munged runs on its own socket with its own key
(``AuthInfo=socket=...``); the controller and the node daemon listen on free ports; the node is
``NodeAddr=127.0.0.1``, so no host name has to resolve. Several clusters (or a system one) can run
side by side.

One catch, seen with ``snakemake-executor-plugin-slurm-jobstep`` 0.6.1 (the SLURM plugins clear
``SLURM_*`` variables inside a job: snakemake/snakemake-executor-plugin-slurm pull request 137 and
issue 164): the job-step plugin drops ``SLURM_CONF`` (and most ``SLURM_*`` variables) before the
``srun`` it runs inside each job, so that ``srun`` would look for /etc/slurm/slurm.conf. :meth:`LocalSlurm.env` therefore puts a directory
first on ``PATH`` whose ``srun`` exports ``SLURM_CONF`` and calls the real one; jobs inherit
``PATH`` (the plugin submits with ``--export=ALL``). Array tasks do not use that ``srun``.

The daemons run in the foreground (``-F``/``-D``), each under ``timeout -s KILL`` as a safety net
against a killed test process leaving them behind; :meth:`LocalSlurm.stop` cancels every job and
stops each daemon by its own pid (TERM, then KILL). Usage::

    with LocalSlurm.start() as cluster:      # or LocalSlurm.start() ... cluster.stop()
        subprocess.run(["sbatch", ...], env=cluster.env())
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "sinfo", "srun", "scancel", "scontrol")
PARTITION = "debug"
SAFETY_TIMEOUT_S = 3600  # the daemons are killed after this long whatever happens to the test


class SlurmUnavailable(RuntimeError):
    """SLURM cannot be started here (not installed, not root, ...); the message says why."""


def _which(name: str) -> str | None:
    return shutil.which(name) or next((p for p in (f"/usr/sbin/{name}", f"/usr/bin/{name}")
                                       if os.access(p, os.X_OK)), None)


def missing_programs() -> list[str]:
    return [n for n in DAEMONS + CLIENTS + ("munge", "unmunge", "timeout") if _which(n) is None]


def why_unavailable() -> str | None:
    """None if a local cluster can be started here, else the reason."""
    missing = missing_programs()
    if missing:
        return (f"SLURM/munge programs not found: {', '.join(missing)} (Debian: apt-get install "
                "slurmctld slurmd slurm-client munge; `.ci/slurm-setup` does it as root)")
    if os.geteuid() != 0:
        return "the local SLURM cluster runs its daemons as root (SlurmUser=root); not root here"
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _mem_mib() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    raise SlurmUnavailable("cannot read MemTotal from /proc/meminfo")


class LocalSlurm:
    """A running munged + slurmctld + slurmd; see the module docstring."""

    def __init__(self, root: Path):
        self.root = root
        self.conf = root / "etc/slurm.conf"
        self.socket = root / "munge-run/munge.socket"
        self.bin = root / "bin"
        self.node = socket.gethostname().split(".")[0] or "localhost"
        self.cpus = len(os.sched_getaffinity(0))
        self.mem_mb = max(512, _mem_mib() - 1024)
        self.procs: dict[str, subprocess.Popen] = {}
        self.startup_seconds = float("nan")

    # ------------------------------------------------------------------ set-up
    @classmethod
    def start(cls, root: str | os.PathLike | None = None, timeout: float = 60) -> "LocalSlurm":
        why = why_unavailable()
        if why:
            raise SlurmUnavailable(why)
        # munged insists that every directory above its socket is world-executable, which pytest's
        # basetemp (0700) is not: the cluster gets its own directory under the system temp dir.
        root = Path(root) if root else Path(tempfile.mkdtemp(prefix="skiacl-slurm-"))
        root.mkdir(parents=True, exist_ok=True)
        root.chmod(0o755)
        self = cls(root)
        try:
            self._write_files()
            self._start_munge(timeout)
            self._spawn("slurmctld", [_which("slurmctld"), "-D", "-f", str(self.conf)])
            self._spawn("slurmd", [_which("slurmd"), "-D", "-f", str(self.conf), "-N", self.node])
            self._wait_idle(timeout)
        except BaseException:
            self.stop()
            raise
        return self

    def _write_files(self) -> None:
        r = self.root
        for d in ("etc", "state", "spool", "log", "run", "bin", "munge", "munge-run"):
            (r / d).mkdir(exist_ok=True)
        (r / "munge").chmod(0o700)
        (r / "munge-run").chmod(0o755)
        key = r / "munge/munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o600)
        self.conf.write_text("\n".join([
            "# generated by tests/slurm_cluster.py: a single-node cluster on localhost",
            "ClusterName=skiaclci",
            f"SlurmctldHost={self.node}(127.0.0.1)",
            f"SlurmctldPort={_free_port()}",
            f"SlurmdPort={_free_port()}",
            "SlurmUser=root",
            "SlurmdUser=root",
            "AuthType=auth/munge",
            "CredType=cred/munge",
            f"AuthInfo=socket={self.socket}",
            f"StateSaveLocation={r}/state",
            f"SlurmdSpoolDir={r}/spool/slurmd-%n",
            f"SlurmctldPidFile={r}/run/slurmctld.pid",
            f"SlurmdPidFile={r}/run/slurmd-%n.pid",
            f"SlurmctldLogFile={r}/log/slurmctld.log",
            f"SlurmdLogFile={r}/log/slurmd-%n.log",
            "ProctrackType=proctrack/linuxproc",
            "TaskPlugin=task/none",
            "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core_Memory",
            "SchedulerType=sched/backfill",
            "ReturnToService=2",
            "MpiDefault=none",
            # no slurmdbd: no accounting, so sacct cannot report job states (use squeue). MinJobAge
            # stays at its default (300 s): finished jobs must stay visible to squeue long enough.
            "AccountingStorageType=accounting_storage/none",
            "JobAcctGatherType=jobacct_gather/none",
            "JobCompType=jobcomp/none",
            f"NodeName={self.node} NodeAddr=127.0.0.1 CPUs={self.cpus} RealMemory={self.mem_mb} State=UNKNOWN",
            f"PartitionName={PARTITION} Nodes={self.node} Default=YES MaxTime=INFINITE State=UP",
            ""]))
        srun = self.bin / "srun"
        srun.write_text("#!/bin/sh\n# the job-step plugin drops SLURM_CONF before srun: restore it\n"
                        f"SLURM_CONF='{self.conf}'; export SLURM_CONF\nexec '{_which('srun')}' \"$@\"\n")
        srun.chmod(0o755)

    def _spawn(self, name: str, argv: list[str]) -> None:
        log = open(self.root / f"log/{name}.out", "wb")
        self.procs[name] = subprocess.Popen(
            [_which("timeout"), "-s", "KILL", str(SAFETY_TIMEOUT_S), *argv], stdin=subprocess.DEVNULL,
            stdout=log, stderr=subprocess.STDOUT, env=self.env(), start_new_session=True)
        log.close()

    def _start_munge(self, timeout: float) -> None:
        m = self.root / "munge"
        self._spawn("munged", [_which("munged"), "-F", f"--socket={self.socket}", f"--key-file={m}/munge.key",
                               f"--pid-file={self.root}/munge-run/munged.pid", f"--seed-file={m}/munged.seed",
                               f"--log-file={self.root}/log/munged.log"])
        deadline = time.monotonic() + timeout
        while True:
            self._check_alive()
            cred = subprocess.run([_which("munge"), "-S", str(self.socket), "-n"], capture_output=True, timeout=10)
            if cred.returncode == 0:
                dec = subprocess.run([_which("unmunge"), "-S", str(self.socket)], input=cred.stdout,
                                     capture_output=True, timeout=10)
                if b"Success" in dec.stdout:
                    return
            if time.monotonic() > deadline:
                raise SlurmUnavailable(f"munged did not answer within {timeout} s: {cred.stderr.decode()[-500:]}"
                                       + self.logs())
            time.sleep(0.2)

    def _wait_idle(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        state = ""
        while time.monotonic() < deadline:
            self._check_alive()
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], capture_output=True, text=True,
                               env=self.env(), timeout=20)
            state = (r.stdout.strip() or r.stderr.strip())
            if r.returncode == 0 and state == "idle":
                return
            time.sleep(0.25)
        raise SlurmUnavailable(f"node not idle after {timeout} s (sinfo: {state!r})" + self.logs())

    def _check_alive(self) -> None:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise SlurmUnavailable(f"{name} exited with code {p.returncode}" + self.logs())

    # ------------------------------------------------------------------ use
    def env(self, base: dict | None = None) -> dict:
        """Environment for SLURM clients and for Snakemake: SLURM_CONF and the srun wrapper on PATH."""
        env = dict(os.environ if base is None else base)
        env["SLURM_CONF"] = str(self.conf)
        env["PATH"] = f"{self.bin}{os.pathsep}{env.get('PATH', '')}"
        return env

    def run(self, *argv: str, timeout: float = 30) -> subprocess.CompletedProcess:
        return subprocess.run(list(argv), capture_output=True, text=True, env=self.env(), timeout=timeout)

    def logs(self, tail: int = 3000) -> str:
        out = []
        for f in sorted((self.root / "log").glob("*")):
            if f.is_file():
                out.append(f"\n--- {f.name} (last {tail} characters)\n" + f.read_text(errors="replace")[-tail:])
        return "".join(out)

    def controller_log(self) -> str:
        f = self.root / "log/slurmctld.log"
        return f.read_text(errors="replace") if f.exists() else ""

    # ------------------------------------------------------------------ tear-down
    def stop(self, timeout: float = 20) -> None:
        """Cancel every job, then stop slurmd, slurmctld and munged, each by its own pid."""
        if self.procs.get("slurmctld") and self.procs["slurmctld"].poll() is None:
            try:
                self.run("scancel", "--full", "--user", "root", timeout=10)
                deadline = time.monotonic() + timeout
                while time.monotonic() < deadline:
                    q = self.run("squeue", "-h", "-t", "PD,R,CG,CF,S", "-o", "%i", timeout=10)
                    if q.returncode != 0 or not q.stdout.strip():
                        break
                    time.sleep(0.5)
            except (OSError, subprocess.SubprocessError):
                pass
        for name in ("slurmd", "slurmctld", "munged"):
            p = self.procs.pop(name, None)
            if p is None or p.poll() is not None:
                continue
            p.send_signal(signal.SIGTERM)  # `timeout` passes TERM on to the daemon
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)  # timeout and the daemon: their own session
                p.wait(10)

    def remove(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> "LocalSlurm":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
