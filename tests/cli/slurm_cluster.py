#!/usr/bin/env python3
"""A one-node Slurm cluster on localhost, for tests: munged with a generated key, slurmctld and
slurmd on a slurm.conf in a temporary directory, free loopback ports, every state, spool, log and
pid file in that directory. Run as root (SlurmUser=root). `with SlurmCluster(tmp) as c:` starts it
and stops every daemon it started (by pid) on the way out, also on failure.

Where Slurm cannot be started (packages missing, a daemon that does not come up), start() raises
SlurmUnavailable with the reason and the daemons' log tails."""
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import time


class SlurmUnavailable(Exception):
    pass


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SlurmCluster:
    def __init__(self, root: pathlib.Path, start_timeout_s: float = 60):
        self.root = pathlib.Path(root)
        self.start_timeout_s = start_timeout_s
        self.procs = []  # (name, Popen) of every daemon started
        self.env = dict(os.environ)

    def _log_tails(self) -> str:
        text = []
        for name in ("munged.log", "slurmctld.log", "slurmd.log"):
            p = self.root / name
            if p.exists():
                lines = p.read_text(errors="replace").splitlines()[-8:]
                text.append(f"--- {name}:\n" + "\n".join(lines))
        return "\n".join(text)

    def _spawn(self, name: str, cmd: list) -> None:
        out = open(self.root / f"{name}.out", "w")
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        self.procs.append((name, proc))

    def start(self) -> "SlurmCluster":
        for tool in ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "sacct"):
            if tool != "sacct" and shutil.which(tool) is None:
                raise SlurmUnavailable(f"{tool} is not on PATH (apt-get install -y slurm-wlm munge)")
        if os.geteuid() != 0:
            raise SlurmUnavailable("the test cluster runs its daemons as root (SlurmUser=root)")
        shutil.rmtree(self.root, ignore_errors=True)
        for d in ("spool/ctld", "spool/d", "munge"):
            (self.root / d).mkdir(parents=True)
        os.chmod(self.root / "munge", 0o700)
        key = self.root / "munge" / "munge.key"
        subprocess.run(["mungekey", "--create", "--force", f"--keyfile={key}"], check=True, capture_output=True)
        os.chmod(key, 0o600)
        self.munge_socket = self.root / "munge" / "munge.socket"
        self._spawn("munged", ["munged", "--foreground", "--force", f"--socket={self.munge_socket}", f"--key-file={key}",
                               f"--log-file={self.root / 'munged.log'}", f"--pid-file={self.root / 'munge' / 'munged.pid'}",
                               f"--seed-file={self.root / 'munge' / 'munged.seed'}"])
        deadline = time.time() + 10
        while not self.munge_socket.exists():
            if time.time() > deadline or self.procs[-1][1].poll() is not None:
                raise SlurmUnavailable("munged did not start\n" + self._log_tails() +
                                       (self.root / "munged.out").read_text(errors="replace"))
            time.sleep(0.05)

        cpus = os.cpu_count() or 1
        ctld_port, d_port = free_port(), free_port()
        conf = self.root / "slurm.conf"
        conf.write_text(f"""ClusterName=clearroute-test
SlurmctldHost=localhost
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={self.munge_socket}
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
StateSaveLocation={self.root / 'spool' / 'ctld'}
SlurmdSpoolDir={self.root / 'spool' / 'd'}
SlurmctldPidFile={self.root / 'slurmctld.pid'}
SlurmdPidFile={self.root / 'slurmd.pid'}
SlurmctldLogFile={self.root / 'slurmctld.log'}
SlurmdLogFile={self.root / 'slurmd.log'}
SlurmctldDebug=info
SlurmdDebug=info
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MaxArraySize=1001
KillWait=5
InactiveLimit=0
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=1000 State=UNKNOWN
PartitionName=bake Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
""")
        self.env["SLURM_CONF"] = str(conf)
        self._spawn("slurmctld", ["slurmctld", "-D", "-i", "-f", str(conf)])
        self._spawn("slurmd", ["slurmd", "-D", "-f", str(conf), "-N", "localhost"])
        deadline = time.time() + self.start_timeout_s
        while True:
            for name, proc in self.procs:
                if proc.poll() is not None:
                    raise SlurmUnavailable(f"{name} exited with {proc.returncode}\n" + self._log_tails())
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], env=self.env, capture_output=True, text=True)
            if r.returncode == 0 and r.stdout.strip() in ("idle", "mixed", "allocated"):
                return self
            if time.time() > deadline:
                raise SlurmUnavailable(f"the node did not become idle in {self.start_timeout_s:.0f} s "
                                       f"(sinfo: {r.stdout.strip() or r.stderr.strip()})\n" + self._log_tails())
            time.sleep(0.3)

    def run(self, cmd: list, **kwargs) -> subprocess.CompletedProcess:
        """A Slurm client command against this cluster."""
        return subprocess.run(cmd, env=self.env, capture_output=True, text=True, **kwargs)

    def stop(self) -> None:
        for name, proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.time() + 10
        for name, proc in reversed(self.procs):
            try:
                proc.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=5)
        self.procs = []

    def __enter__(self) -> "SlurmCluster":
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc) -> None:
        self.stop()
