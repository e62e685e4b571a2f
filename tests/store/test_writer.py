"""Group commit (app.store.writer): a burst of inserts shares a transaction,
every accepted insert lands exactly once, a row that breaks a constraint
fails alone, and nothing queued is lost when the writer stops."""

import threading
import time

import pytest
from sqlalchemy import Column, Integer, MetaData, String, Table, create_engine, func, insert, select
from sqlalchemy.exc import IntegrityError, OperationalError

from app.store.writer import GroupWriter

PROBE = Table("writer_probe", MetaData(), Column("id", Integer, primary_key=True), Column("k", String(40), unique=True))


@pytest.fixture()
def engine(factory):
    engine = factory.kw["bind"]
    PROBE.metadata.create_all(engine)
    return engine


def _put(key, pause_s=0.0):
    """Work for the writer: insert key (after pause_s inside the transaction); the new id."""

    def work(conn):
        time.sleep(pause_s)
        return conn.execute(insert(PROBE).values(k=key).returning(PROBE.c.id)).scalar_one()

    return work


def _keys(engine):
    with engine.connect() as c:
        return sorted(c.execute(select(PROBE.c.k)).scalars())


def test_a_burst_shares_one_transaction_and_every_insert_lands_once(engine):
    writer = GroupWriter(engine)
    first = writer.submit(_put("k000", pause_s=0.3))  # holds the writer while the burst queues
    rest = [writer.submit(_put(f"k{i:03d}")) for i in range(1, 100)]
    ids = [f.result(timeout=30) for f in [first, *rest]]
    assert len(set(ids)) == 100
    assert _keys(engine) == [f"k{i:03d}" for i in range(100)]
    assert writer.transactions <= 2  # 100 inserts, at most two commits (one fsync each on SQLite)
    writer.close()


def test_a_row_that_breaks_a_constraint_fails_alone(engine):
    writer = GroupWriter(engine)
    writer.submit(_put("taken")).result(timeout=30)
    hold = writer.submit(_put("hold", pause_s=0.3))
    futures = {k: writer.submit(_put(k)) for k in ("a", "b", "taken", "c", "d")}
    hold.result(timeout=30)
    with pytest.raises(IntegrityError):
        futures["taken"].result(timeout=30)
    assert all(futures[k].result(timeout=30) for k in "abcd")
    assert _keys(engine) == ["a", "b", "c", "d", "hold", "taken"]
    writer.close()


def test_close_writes_everything_queued_then_stops_and_a_later_submit_starts_again(engine):
    writer = GroupWriter(engine)
    futures = [writer.submit(_put("slow", pause_s=0.2))] + [writer.submit(_put(f"q{i}")) for i in range(20)]
    writer.close()
    assert all(f.done() and f.exception() is None for f in futures)
    assert not writer.running
    assert writer.submit(_put("after")).result(timeout=30)
    writer.close()
    assert "after" in _keys(engine)


def test_an_idle_writer_stops_its_thread_and_wakes_on_the_next_submit(engine):
    writer = GroupWriter(engine, idle_s=0.05)
    writer.submit(_put("one")).result(timeout=30)
    deadline = time.monotonic() + 10
    while writer.running and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not writer.running
    assert writer.submit(_put("two")).result(timeout=30)
    assert _keys(engine) == ["one", "two"]
    writer.close()


def test_a_cancelled_submission_is_never_written(engine):
    writer = GroupWriter(engine)
    hold = writer.submit(_put("hold", pause_s=0.3))
    gone = writer.submit(_put("gone"))
    assert gone.cancel()  # the client went away before its turn
    kept = writer.submit(_put("kept"))
    hold.result(timeout=30), kept.result(timeout=30)
    writer.close()
    assert _keys(engine) == ["hold", "kept"]


def test_an_unreachable_database_fails_each_waiter_instead_of_hanging(tmp_path):
    engine = create_engine(f"sqlite:///{tmp_path}/no/such/dir/x.db")
    writer = GroupWriter(engine)
    for _ in range(2):  # the writer survives and reports again
        with pytest.raises(OperationalError):
            writer.submit(_put("x")).result(timeout=30)
    writer.close()


def test_concurrent_submitters_from_many_threads(engine):
    writer = GroupWriter(engine)
    out, lock = [], threading.Lock()

    def client(c):
        for i in range(25):
            v = writer.submit(_put(f"c{c}-{i}")).result(timeout=30)
            with lock:
                out.append(v)

    threads = [threading.Thread(target=client, args=(c,)) for c in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    writer.close()
    assert len(out) == len(set(out)) == 200
    with engine.connect() as c:
        assert c.execute(select(func.count()).select_from(PROBE)).scalar() == 200
