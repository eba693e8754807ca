"""IK seed tables on disk (tasks/seed_table_cache.py): what is loaded is what was built."""

from __future__ import annotations

import numpy as np

from gandi_tasks import seed_table_cache as stc


def table() -> dict:
    return {
        (0, 0): [(np.array([0.1, -0.2, 0.3]), 1), (np.array([1e-17, 2.0, -3.5]), 0)],
        (2, -1): [],
        (1, 0): [(np.array([np.pi, 0.0, -np.e]), 1)],
    }


def assert_same(a: dict, b: dict) -> None:
    assert list(a) == list(b)  # cells in their order
    for cell in a:
        assert [branch for _, branch in a[cell]] == [branch for _, branch in b[cell]]
        for (x, _), (y, _) in zip(a[cell], b[cell]):
            np.testing.assert_array_equal(x, y)  # bit for bit


def test_a_saved_table_loads_bit_for_bit_with_its_cells_in_order(tmp_path):
    stc.save_table(tmp_path / "t.npz", table())
    assert_same(stc.load_table(tmp_path / "t.npz"), table())
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]  # no temporary file left


def test_the_second_process_loads_what_the_first_built(tmp_path, monkeypatch):
    monkeypatch.setenv(stc.CACHE_ENV, str(tmp_path))
    builds = []
    build = lambda: builds.append(1) or table()  # noqa: E731
    first = stc.cached_seed_table("bin:0.5x0.3", [stc], build)
    second = stc.cached_seed_table("bin:0.5x0.3", [stc], build)
    assert len(builds) == 1
    assert_same(first, second)
    (path,) = tmp_path.iterdir()
    assert path.name.startswith("bin_0.5x0.3-")  # a file name safe on every system
    stc.cached_seed_table("bin:0.6x0.3", [stc], build)  # another name is another table
    assert len(builds) == 2


def test_a_file_that_does_not_load_is_rebuilt_and_replaced(tmp_path, monkeypatch):
    monkeypatch.setenv(stc.CACHE_ENV, str(tmp_path))
    stc.cached_seed_table("t", [stc], table)
    (path,) = tmp_path.iterdir()
    path.write_bytes(b"half a file")
    builds = []
    assert_same(stc.cached_seed_table("t", [stc], lambda: builds.append(1) or table()), table())
    assert builds == [1]
    assert_same(stc.load_table(path), table())


def test_off_builds_every_time_and_an_unwritable_folder_still_gives_the_table(tmp_path, monkeypatch):
    builds = []
    build = lambda: builds.append(1) or table()  # noqa: E731
    monkeypatch.setenv(stc.CACHE_ENV, "off")
    stc.cached_seed_table("t", [stc], build)
    stc.cached_seed_table("t", [stc], build)
    assert len(builds) == 2
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv(stc.CACHE_ENV, str(blocker / "tables"))  # a folder under a regular file
    assert_same(stc.cached_seed_table("t", [stc], build), table())
    assert len(builds) == 3


def test_the_key_follows_the_name_and_the_building_source():
    import gandi_tasks.side_grasp as sg

    assert stc.table_key("a", [sg]) != stc.table_key("a", [sg, stc])
    assert stc.table_key("a", [sg]) == stc.table_key("a", [sg])
    assert stc.table_key("a", [sg]) != stc.table_key("b", [sg])
