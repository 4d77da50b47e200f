"""Sweeps: local, on a Dask LocalCluster (2 worker processes) and sharded + merged give the
same points.csv byte for byte; a worker killed mid-sweep loses no point; a sweep interrupted
on the cluster resumes."""

import os
import pickle
import signal

import pytest

import vibrosync
from vibrosync import SweepPlan


def read(p):
    with open(p, "rb") as f:
        return f.read()


@pytest.fixture(scope="module")
def reference(tmp_path_factory, request):
    """The small sweep run by the command line: the table every other run must equal."""
    from conftest import SMALL_SWEEP

    d = tmp_path_factory.mktemp("ref")
    desc = d / "small-regions.toml"
    desc.write_text(SMALL_SWEEP)
    cli = request.getfixturevalue("cli")
    cli("sweep", desc, "--out", d / "cli", "--no-plots")
    return desc, read(d / "cli" / "points.csv")


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_local_sweep_equals_the_cli_table_and_returns_its_columns(reference, tmp_path):
    desc, table = reference
    df = vibrosync.sweep(desc, tmp_path / "py")
    assert read(tmp_path / "py" / "points.csv") == table
    header = table.decode().splitlines()[0].split(",")
    assert list(df.columns) == header and len(df) == 20
    assert (df["status"] == "ok").all()
    assert df.attrs["computed"] == 20
    # In memory, from a TOML text: the same table.
    assert vibrosync.sweep(desc.read_text(), return_csv=True).encode() == table
    # Rerun on the directory: nothing computed.
    again = vibrosync.sweep(desc, tmp_path / "py")
    assert again.attrs["computed"] == 0 and again.attrs["skipped"] == 20


def test_a_plan_pickles_whole_and_refuses_another_sweep_directory(reference, tmp_path):
    desc, _ = reference
    p = SweepPlan(desc)
    q = pickle.loads(pickle.dumps(p))
    assert q.fingerprint == p.fingerprint and len(q) == 20 and q.axes == p.axes
    assert q.scenario(3) == p.scenario(3)
    vibrosync.sweep(desc, tmp_path / "d")
    other = desc.read_text().replace("count = 4", "count = 3")
    with pytest.raises(vibrosync.SweepError) as ei:
        vibrosync.sweep(other, tmp_path / "d")
    assert "holds another sweep" in str(ei.value)
    with pytest.raises(vibrosync.SweepError) as ei:
        SweepPlan(desc.read_text().replace('path = "eta"', 'path = "rotor[1].mas"'))
    assert ei.value.path == "axis[1].path"


def test_dask_sweep_equals_the_local_table_byte_for_byte(reference, client, tmp_path):
    desc, table = reference
    seen = []
    df = vibrosync.sweep(
        desc, tmp_path / "dask", client=client, batch_size=3, progress=lambda d, t: seen.append((d, t))
    )
    assert read(tmp_path / "dask" / "points.csv") == table
    assert len(df) == 20 and df.attrs["computed"] == 20
    assert seen[-1] == (20, 20) and len(seen) == 7  # ceil(20 / 3) batches
    # The journal is the local sweep's: the command line resumes from it with nothing to do.
    assert len(read(tmp_path / "dask" / "points.jsonl").splitlines()) == 20


def test_a_worker_killed_mid_sweep_loses_no_point(reference, client, tmp_path):
    desc, table = reference
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(done, total):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(done)

    vibrosync.sweep(desc, tmp_path / "k", client=client, batch_size=2, progress=kill_one)
    assert killed and killed[0] < 20
    assert read(tmp_path / "k" / "points.csv") == table
    client.wait_for_workers(2, timeout=60)


def test_a_sweep_interrupted_on_the_cluster_resumes(reference, client, tmp_path):
    desc, table = reference

    class Stop(Exception):
        pass

    def stop_after_two(done, total):
        if done >= 4:
            raise Stop()

    with pytest.raises(Stop):
        vibrosync.sweep(desc, tmp_path / "r", client=client, batch_size=2, progress=stop_after_two)
    assert not (tmp_path / "r" / "points.csv").exists()
    journal = read(tmp_path / "r" / "points.jsonl").splitlines()
    assert 4 <= len(journal) < 20
    df = vibrosync.sweep(desc, tmp_path / "r", client=client, batch_size=2)
    assert df.attrs["skipped"] == len(journal) and df.attrs["computed"] == 20 - len(journal)
    assert read(tmp_path / "r" / "points.csv") == table


def test_shards_from_python_and_the_cli_merge_equal_the_local_table(reference, cli, tmp_path):
    desc, table = reference
    dirs = []
    for k in (1, 2, 3):
        d = tmp_path / f"share{k}"
        df = vibrosync.sweep(desc, d, shard=f"{k}/3")
        assert all(i % 3 == k - 1 for i in df["index"])
        dirs.append(d)
    cli("sweep", "merge", *dirs, "--out", tmp_path / "merged")
    assert read(tmp_path / "merged" / "points.csv") == table
    # Without share 2: reported by point, no table.
    p = cli("sweep", "merge", dirs[0], dirs[2], "--out", tmp_path / "part", check=False)
    assert p.returncode != 0
    assert "missing point 1 (r_psi = 0.4, eta = " in p.stdout and "of share 2/3" in p.stdout
    assert not (tmp_path / "part" / "points.csv").exists()
    with pytest.raises(vibrosync.SweepError) as ei:
        vibrosync.sweep(desc, tmp_path / "x", shard="4/3")
    assert ei.value.path == "--shard"


def test_ctrl_c_stops_a_local_sweep_and_the_same_call_continues(reference, tmp_path, sigint):
    import threading
    import time

    desc, table = reference
    d = tmp_path / "c"
    journal = d / "points.jsonl"

    def ctrl_c_after_the_first_point():
        # Ctrl-C once the first point is in the journal, however fast the points are (about
        # 25 ms each on one thread, 20 points): the sweep is then surely running.
        deadline = time.perf_counter() + 30.0
        while time.perf_counter() < deadline:
            if journal.exists() and read(journal).count(b"\n") >= 1:
                break
            time.sleep(0.002)
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=ctrl_c_after_the_first_point)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        vibrosync.sweep(desc, d, threads=1)
    took = time.perf_counter() - t0
    timer.join()
    assert took < 1.0, took
    done = len(read(d / "points.jsonl").splitlines())
    assert 1 <= done < 20 and not (d / "points.csv").exists()
    df = vibrosync.sweep(desc, d)
    assert df.attrs["skipped"] == done
    assert read(d / "points.csv") == table
