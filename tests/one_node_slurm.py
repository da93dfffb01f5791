"""A throw-away one-node SLURM cluster on this machine, for the tests and for measurements.

Debian's ``slurm-wlm`` and ``munge`` (tools/ensure-test-deps) run as root inside a private
network namespace: ``slurmctld`` binds 0.0.0.0:6817 and ``slurmd`` 0.0.0.0:6818 whatever the
configuration says, so a namespace of their own (``unshare -n``, held by a ``sleep`` process
and entered with ``nsenter``) is what keeps every listener unreachable from outside. Inside it,
glibc's ``getaddrinfo(AI_ADDRCONFIG)`` ignores loopback addresses and both daemons die with
``Unable to resolve "(null)"``; one documentation address on lo (192.0.2.1/32) fixes that.
A requeued job waits ``cred_expire`` seconds before it may start again (SLURM's default 120 s;
10 s here, so that the requeue test takes seconds). A job of partition ``urgent`` preempts
jobs of the default partition ``test`` (``PreemptType=preempt/partition_prio``,
``PreemptMode=REQUEUE``: a preempted job gets SIGTERM, then SIGKILL after ``KillWait``, 10 s
here, and is requeued by SLURM), as a site's high-priority partition does. munged gets its own key, socket, pid, log and seed files and slurm.conf names the socket, so
nothing under /etc is read or written. All state, spool, pid and log files live in one
temporary directory, removed by :meth:`Cluster.stop`. There is no slurmdbd: accounting is off
(``sacct`` does not work) and ``jobcomp/filetxt`` records every finished job in one line.

    /usr/bin/python3 tests/one_node_slurm.py -- COMMAND ...   # start, run COMMAND inside, stop

runs COMMAND inside the namespace with ``SLURM_CONF`` set (sbatch, squeue, campaigns/run
--slurm, campaigns/status all work there) and exits with its status;

    /usr/bin/python3 tests/one_node_slurm.py --overhead N [--work S]

measures the scheduler's overhead per task (:func:`measure_overhead`, docs/cluster.md).
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "scontrol", "scancel")


class Unavailable(RuntimeError):
    """SLURM cannot be started here; the message says why (tests skip with it)."""


def why_unavailable():
    """None if a cluster can be tried, else the reason (not root, a command missing)."""
    if os.geteuid() != 0:
        return "not root: slurmd must run as root (SlurmUser=root) in a private network namespace"
    missing = [c for c in ("unshare", "nsenter", "ip") + DAEMONS + CLIENTS if shutil.which(c) is None
               and not os.path.exists(f"/usr/sbin/{c}")]
    if missing:
        return f"missing commands {missing} (tools/ensure-test-deps installs slurm-wlm and munge)"
    return None


def _conf(tmp, host, cpus):
    return f"""# one-node test cluster (tests/one_node_slurm.py)
ClusterName=test
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={tmp}/munge.socket,cred_expire=10
StateSaveLocation={tmp}/state
SlurmdSpoolDir={tmp}/spool
SlurmctldPidFile={tmp}/slurmctld.pid
SlurmdPidFile={tmp}/slurmd.pid
SlurmctldLogFile={tmp}/slurmctld.log
SlurmdLogFile={tmp}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc={tmp}/jobcomp.txt
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=10
MaxArraySize=10001
SchedulerParameters=sched_interval=2
PreemptType=preempt/partition_prio
PreemptMode=REQUEUE
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP PriorityTier=1
PartitionName=urgent Nodes={host} MaxTime=INFINITE State=UP PriorityTier=2 PreemptMode=OFF
"""


class Cluster:
    """munged, slurmctld and slurmd in a private network namespace; ``run`` executes a command
    there. ``start`` waits (at most ``timeout`` s) until the node is idle."""

    def __init__(self, cpus=None):
        self.cpus = cpus or os.cpu_count()
        self.tmp = None
        self.holder = None
        self.netns = None       # the namespace's /proc/PID/ns/net link: every process in it is ours

    @property
    def env(self):
        return dict(os.environ, SLURM_CONF=os.path.join(self.tmp, "slurm.conf"))

    @property
    def jobcomp(self):
        """The jobcomp/filetxt file (one line per finished job)."""
        return os.path.join(self.tmp, "jobcomp.txt")

    def wrap(self, cmd):
        """``cmd`` (a list) as a command run inside the namespace."""
        return ["nsenter", "-t", str(self.holder.pid), "-n", "--", *cmd]

    def run(self, cmd, **kw):
        """subprocess.run of ``cmd`` inside the namespace with SLURM_CONF set (text output)."""
        kw.setdefault("env", self.env)
        kw.setdefault("capture_output", True)
        kw.setdefault("text", True)
        kw.setdefault("timeout", 120)
        return subprocess.run(self.wrap(cmd), **kw)

    def start(self, timeout=60):
        why = why_unavailable()
        if why:
            raise Unavailable(why)
        self.tmp = tempfile.mkdtemp(prefix="slurm-test-")
        for d in ("state", "spool"):
            os.makedirs(os.path.join(self.tmp, d))
        host = socket.gethostname().split(".")[0]
        with open(os.path.join(self.tmp, "slurm.conf"), "w") as f:
            f.write(_conf(self.tmp, host, self.cpus))
        key = os.path.join(self.tmp, "munge.key")
        with open(key, "wb") as f:
            f.write(os.urandom(1024))
        os.chmod(key, 0o400)
        self.holder = subprocess.Popen(
            ["unshare", "-n", "sh", "-c", "ip link set lo up && ip addr add 192.0.2.1/32 dev lo "
             "&& echo ready && exec sleep infinity"], stdout=subprocess.PIPE, text=True,
            stderr=subprocess.PIPE)
        ready = self.holder.stdout.readline().strip() == "ready"
        if ready:
            self.netns = os.readlink(f"/proc/{self.holder.pid}/ns/net")
        if not ready:
            err = self.holder.stderr.read()
            self.holder.wait()
            self.holder = None
            self.stop()
            raise Unavailable(f"no private network namespace (unshare -n): {err.strip()}")
        t = self.tmp
        steps = [["munged", "--force", f"--key-file={key}", f"--socket={t}/munge.socket",
                  f"--pid-file={t}/munged.pid", f"--log-file={t}/munged.log",
                  f"--seed-file={t}/munged.seed"],
                 ["slurmctld", "-i"], ["slurmd"]]
        for cmd in steps:
            r = self.run(cmd)
            if r.returncode != 0:
                log = self.log(cmd[0])
                self.stop()
                raise Unavailable(f"{cmd[0]} did not start ({r.returncode}): "
                                  f"{(r.stderr or log).strip()[-500:]}")
        deadline = time.time() + timeout
        while time.time() < deadline:
            r = self.run(["sinfo", "-h", "-o", "%T"])
            if r.returncode == 0 and r.stdout.strip() == "idle":
                return self
            time.sleep(0.5)
        state = r.stdout.strip() or r.stderr.strip()
        logs = self.log("slurmctld")[-300:] + self.log("slurmd")[-300:]
        self.stop()
        raise Unavailable(f"the node did not become idle in {timeout} s ({state}): {logs}")

    def log(self, daemon):
        path = os.path.join(self.tmp or "", f"{daemon}.log")
        return open(path).read() if os.path.exists(path) else ""

    def _pid(self, name):
        try:
            return int(open(os.path.join(self.tmp, f"{name}.pid")).read().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def stop(self):
        """Cancel every job, stop the daemons (scontrol shutdown, then their pids), end the
        namespace holder and remove the state directory."""
        if self.holder is not None and self.holder.poll() is None:
            self.run(["scancel", "--full", "--user=root"], timeout=30)
            self.run(["scontrol", "shutdown"], timeout=30)
            deadline = time.time() + 15
            while time.time() < deadline and any(
                    self._alive(self._pid(n)) for n in ("slurmctld", "slurmd")):
                time.sleep(0.3)
        for name in ("slurmd", "slurmctld", "munged"):
            pid = self._pid(name) if self.tmp else None
            if self._alive(pid):
                os.kill(pid, signal.SIGTERM)
                for _ in range(30):
                    if not self._alive(pid):
                        break
                    time.sleep(0.1)
                else:
                    os.kill(pid, signal.SIGKILL)
        self._end_namespace_processes()
        if self.holder is not None:
            self.holder.kill()
            self.holder.wait()
            self.holder = None
        if self.tmp and not os.environ.get("KEEP_SLURM_TEST_DIR"):
            shutil.rmtree(self.tmp, ignore_errors=True)

    def _end_namespace_processes(self):
        """SIGTERM, then SIGKILL, every process left in the private namespace but its holder (a
        slurmstepd whose job was running at shutdown outlives slurmd)."""
        if not self.netns:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            left = []
            for pid in (int(d) for d in os.listdir("/proc") if d.isdigit()):
                if self.holder is not None and pid == self.holder.pid:
                    continue
                try:
                    if os.readlink(f"/proc/{pid}/ns/net") == self.netns and self._alive(pid):
                        os.kill(pid, sig)
                        left.append(pid)
                except OSError:
                    continue
            for _ in range(30):
                if not any(self._alive(p) for p in left):
                    break
                time.sleep(0.1)

    @staticmethod
    def _alive(pid):
        if not pid:
            return False
        try:
            os.kill(pid, 0)
        except OSError:
            return False
        try:        # a zombie is not alive
            return open(f"/proc/{pid}/stat").read().split(")")[-1].split()[0] != "Z"
        except OSError:
            return False


def measure_overhead(cluster, n=20, work=1.0):
    """Scheduler overhead per task (s of a core) from an array of ``n`` tasks that each sleep
    ``work`` s on all CPUs of the node: (makespan * cpus - n * work) / n, the makespan from
    submission to the end of the last task as the tasks themselves stamp it (wall clock, ns);
    also the latency from submission to the first task's start. Returns a dict of both."""
    stamps = os.path.join(cluster.tmp, "overhead")
    os.makedirs(stamps, exist_ok=True)
    wrap = (f'a=$(date +%s.%N); sleep {work}; b=$(date +%s.%N); '
            f'echo "$a $b" > {stamps}/$SLURM_ARRAY_TASK_ID')
    t0 = time.time()
    r = cluster.run(["sbatch", "--parsable", f"--array=0-{n - 1}", "-o", "/dev/null",
                     "--wrap", wrap])
    if r.returncode != 0:
        raise RuntimeError(f"sbatch failed: {r.stderr.strip()}")
    deadline = time.time() + 60 + 10 * n * work
    while len(os.listdir(stamps)) < n and time.time() < deadline:
        time.sleep(0.1)
    starts, ends = zip(*(map(float, open(os.path.join(stamps, f)).read().split())
                         for f in os.listdir(stamps)))
    makespan = max(ends) - t0
    return {"tasks": n, "work_s": work, "cpus": cluster.cpus, "makespan_s": makespan,
            "first_start_s": min(starts) - t0,
            "overhead_per_task_s": (makespan * cluster.cpus - n * work) / n}


def main(argv):
    if argv[:1] == ["--overhead"]:
        n = int(argv[1]) if len(argv) > 1 else 20
        work = float(argv[argv.index("--work") + 1]) if "--work" in argv else 1.0
        cluster = Cluster()
        try:
            cluster.start()
            print(measure_overhead(cluster, n, work))
            return 0
        except Unavailable as err:
            sys.exit(f"one_node_slurm: {err}")
        finally:
            cluster.stop()
    if "--" not in argv or argv.index("--") == len(argv) - 1:
        sys.exit("usage: tests/one_node_slurm.py -- COMMAND ...")
    cmd = argv[argv.index("--") + 1:]
    cluster = Cluster()
    try:
        cluster.start()
    except Unavailable as err:
        sys.exit(f"one_node_slurm: {err}")
    try:
        print(f"one_node_slurm: cluster up (state in {cluster.tmp})", file=sys.stderr, flush=True)
        return subprocess.run(cluster.wrap(cmd), env=cluster.env).returncode
    finally:
        cluster.stop()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
