"""The scheduling of campaigns/friction (lib/campaigns/jobqueue.py) on fake jobs: order, needs, slots,
failures, re-planning, the deadline and an interrupt, without processes or YADE."""
import dataclasses

from lib.campaigns import jobqueue


@dataclasses.dataclass(frozen=True)
class Job:
    out: str
    needs: tuple = ()
    kind: str = "run"
    method: str = "c"


class Proc:
    """A fake process that ends after ``ticks`` polls (None: only when stopped), then calls
    ``on_end``."""

    def __init__(self, ticks, on_end):
        self.ticks, self.on_end, self.stopped = ticks, on_end, False

    def poll(self):
        if self.stopped:
            return -15
        if self.ticks is None or self.ticks > 0:
            self.ticks = None if self.ticks is None else self.ticks - 1
            return None
        self.on_end()
        return 0

    def wait(self):
        return 0


class World:
    """Results and a clock the fake jobs act on: a job writes its result when it ends, unless
    it is one of ``fails``."""

    def __init__(self, length=None, fails=(), now=0.0):
        self.results, self.length, self.fails, self.now = set(), length or {}, set(fails), now
        self.started, self.stopped, self.lines, self.procs = [], [], [], {}

    def launch(self, job):
        self.started.append(job.out)
        end = (lambda: None) if job.out in self.fails else (lambda: self.results.add(job.out))
        proc = self.procs[job.out] = Proc(self.length.get(job.out, 1), end)
        return proc

    def complete(self, out):
        return out in self.results

    def stop(self, proc, job):
        proc.stopped = True
        self.stopped.append(job.out)

    def say(self, text, error=False):
        self.lines.append(text)


def queue(world, todo, slots=2, replan=None, **kw):
    return jobqueue.Queue(todo, slots, launch=world.launch, stop=world.stop,
                          complete=world.complete, say=world.say, clock=lambda: world.now,
                          replan=replan or (lambda started: ([], [])), **kw)


def test_jobs_start_in_order_on_free_slots_and_wait_for_what_they_need():
    w = World(length={"a": 1, "b": 5})
    jobs = [Job("a"), Job("b"), Job("c", needs=("a",)), Job("d")]
    q = queue(w, jobs, replan=lambda started: ([j for j in jobs if j.out not in started], []))
    q.run(pause=0)
    assert w.started == ["a", "b", "c", "d"]
    assert [j.out for j in q.done] == ["a", "c", "b", "d"]     # c waited for a, d for a slot
    assert not q.failed and not q.later
    assert "start c a" in w.lines and "done   a" in w.lines


def test_a_failed_job_skips_what_starts_from_it_and_a_kept_failure_counts():
    w = World(fails={"a"})
    jobs = [Job("a"), Job("b", needs=("a",)), Job("c", needs=("k",))]
    kept = [Job("k")]
    q = queue(w, jobs, slots=1, kept_failed=kept,
              replan=lambda started: ([j for j in jobs if j.out not in started], []))
    q.run(pause=0)
    assert w.started == ["a"]
    assert [j.out for j in q.failed] == ["k", "a", "b", "c"]
    assert "FAILED a" in w.lines and "skipped b: what it starts from failed" in w.lines


def test_replanning_adds_and_drops_jobs():
    """A slope found unsteady: the job above it is dropped, the one below added."""
    w = World(length={"top": 1, "high": 1})
    first = [Job("top"), Job("high")]
    q = queue(w, first, slots=1, replan=lambda started: (
        [] if "low" in started else [Job("low")], []))
    q.run(pause=0)
    assert w.started == ["top", "low"]
    assert "added  c run low" in w.lines
    assert "dropped high: above the slope where the mixture stopped flowing steadily" in w.lines


def test_a_deadline_leaves_what_does_not_fit_and_what_waits_on_it():
    w = World(now=0.0)
    jobs = [Job("long"), Job("short"), Job("after", needs=("long",))]
    cost = {"long": 600.0, "short": 60.0, "after": 60.0}
    q = queue(w, jobs, deadline=300.0, until="12:00", cost=lambda j: cost[j.out],
              replan=lambda started: ([j for j in jobs if j.out not in started], []))
    q.run(pause=0)
    assert w.started == ["short"]
    assert [j.out for j in q.later] == ["long", "after"]
    assert "left for the next sitting: long (up to 10 core-min, does not end by 12:00)" in w.lines
    assert "left for the next sitting: after (after long)" in w.lines


def test_at_the_deadline_a_ramp_is_stopped_once_and_a_run_is_paused():
    w = World(length={"ramp": None, "run": None})
    jobs = [Job("ramp", kind="ramp", method="a"), Job("run")]
    q = queue(w, jobs, deadline=100.0, cost=lambda j: 10.0)
    q.fill()
    assert w.started == ["ramp", "run"]
    w.now = 101.0
    q.stop_at_deadline()
    q.stop_at_deadline()
    assert w.stopped == ["ramp"]                   # once: the chute run stops itself
    w.procs["run"].stopped = True                  # campaigns/run --until: checkpointed
    q.collect()
    assert {j.out for j in q.later} == {"ramp", "run"} and not q.failed and not q.done
    assert "paused run: stopped at the deadline" in w.lines


def test_stop_all_stops_every_running_job():
    w = World(length={"a": None, "b": None})
    q = queue(w, [Job("a"), Job("b", kind="ramp")])
    q.fill()
    q.stop_all()
    assert w.stopped == ["a", "b"]
