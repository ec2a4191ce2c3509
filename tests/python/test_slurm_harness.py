"""The one-node Slurm cluster of the tests (tests/slurm/one_node_slurm.sh) schedules for real:
an array's tasks run, two at once on two CPUs, never more than its %N throttle allows; a job
with --dependency=afterok runs after them, and is cancelled, never run, when a task fails
(--kill-on-invalid-dep=yes). What `obsloc sweep --slurm` relies on (sbatch --parsable, squeue)."""
import os
import subprocess
import time

from slurm_cluster import one_node_slurm

WAIT_S = 60  # bound on a job set's run: it takes seconds


def slurm(env, *args):
    """A Slurm command's stdout; an AssertionError with its stderr if it fails."""
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env,
                       timeout=60)
    if p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, args))} failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


def sbatch(env, out, *args):
    """Submits with `sbatch --parsable` (its output into out); the job id."""
    text = slurm(env, "sbatch", "--parsable", f"--chdir={out}",
                 f"--output={out}/slurm-%A_%a.out", *args).strip()
    job_id = text.split(";")[0]  # --parsable: "ID" or "ID;CLUSTER"
    assert job_id.isdigit(), f"sbatch --parsable printed {text!r}"
    return job_id


def wait_gone(env, job_ids):
    """Polls squeue until none of job_ids (nor any task of theirs, ID_N or ID_[...]) is listed."""
    deadline = time.monotonic() + WAIT_S
    while True:
        listed = slurm(env, "squeue", "--noheader", "--format=%i").split()
        if not [j for j in listed if j.split("_")[0] in job_ids]:
            return
        if time.monotonic() > deadline:
            raise AssertionError(f"jobs {job_ids} still queued after {WAIT_S} s:\n"
                                 + slurm(env, "squeue", "--format=%i %T %r"))
        time.sleep(0.2)


def job_field(env, job_id, key):
    """KEY=VALUE of `scontrol show job -o` (finished jobs stay there for MinJobAge, 300 s)."""
    fields = dict(f.split("=", 1) for f in slurm(env, "scontrol", "show", "job", "-o",
                                                 job_id).split() if "=" in f)
    return fields[key]


# A task writes "TASK START END" (wall-clock seconds) into a file of its own when it ends.
TASK = ('s=$(date +%s.%N); sleep {sleep}; '
        'echo "$SLURM_ARRAY_TASK_ID $s $(date +%s.%N)" > {out}/{name}_$SLURM_ARRAY_TASK_ID')


def read_tasks(out, name):
    tasks = {}
    for path in sorted(out.glob(f"{name}_*")):
        task, start, end = path.read_text().split()
        tasks[int(task)] = (float(start), float(end))
    return tasks


def most_at_once(intervals):
    """The largest number of the (start, end) intervals that overlap at one instant."""
    events = sorted([(s, 1) for s, _ in intervals] + [(e, -1) for _, e in intervals])
    running = most = 0
    for _, step in events:  # at equal times an end (-1) comes before a start
        running += step
        most = max(most, running)
    return most


def test_array_throttle_and_afterok(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    cpus = len(os.sched_getaffinity(0))  # the node's CPUs (one_node_slurm.sh: nproc)
    with one_node_slurm(tmp_path) as env:
        # Two 1-CPU tasks at a time: on 2 CPUs both throttle and node allow 2, and they do run
        # together (select/cons_tres, CR_CPU). Then a %1 array, where the node would allow 2.
        wide = sbatch(env, out, "--array=0-3%2", "--wrap",
                      TASK.format(sleep=1, out=out, name="wide"))
        narrow = sbatch(env, out, "--array=0-2%1", f"--dependency=afterok:{wide}",
                        "--kill-on-invalid-dep=yes", "--wrap",
                        TASK.format(sleep=1, out=out, name="narrow"))
        merge = sbatch(env, out, f"--dependency=afterok:{wide}:{narrow}",
                       "--kill-on-invalid-dep=yes", "--wrap", f"date +%s.%N > {out}/merged")
        wait_gone(env, {wide, narrow, merge})
        assert job_field(env, merge, "JobState") == "COMPLETED"

    wide_tasks, narrow_tasks = read_tasks(out, "wide"), read_tasks(out, "narrow")
    assert sorted(wide_tasks) == [0, 1, 2, 3]
    assert sorted(narrow_tasks) == [0, 1, 2]
    assert most_at_once(wide_tasks.values()) == min(2, cpus), wide_tasks
    assert most_at_once(narrow_tasks.values()) == 1, narrow_tasks
    # afterok: each job started after every task it depends on ended.
    assert min(s for s, _ in narrow_tasks.values()) >= max(e for _, e in wide_tasks.values())
    merged = float((out / "merged").read_text())
    assert merged >= max(e for _, e in list(wide_tasks.values()) + list(narrow_tasks.values()))


def test_failed_task_cancels_afterok_job(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with one_node_slurm(tmp_path) as env:
        array = sbatch(env, out, "--array=0-3%2", "--wrap",
                       f'touch {out}/ran_$SLURM_ARRAY_TASK_ID; [ "$SLURM_ARRAY_TASK_ID" != 1 ]')
        merge = sbatch(env, out, f"--dependency=afterok:{array}", "--kill-on-invalid-dep=yes",
                       "--wrap", f"touch {out}/merged")
        wait_gone(env, {array, merge})
        assert job_field(env, f"{array}_1", "JobState") == "FAILED"
        assert job_field(env, f"{array}_1", "ExitCode") == "1:0"
        assert job_field(env, f"{array}_0", "JobState") == "COMPLETED"
        assert job_field(env, merge, "JobState") == "CANCELLED"
        assert job_field(env, merge, "Reason") == "DependencyNeverSatisfied"
    assert sorted(p.name for p in out.glob("ran_*")) == [f"ran_{i}" for i in range(4)]
    assert not (out / "merged").exists()
