"""numba's cache of the kernel follows every one of its sources."""

from pathlib import Path
from types import SimpleNamespace

from parashock.forward import kernelcache
from parashock.forward.kernel_block import solve_cases
from parashock.forward.kernelcache import STAMP, refresh, sources_digest


def _cache_folder(tmp_path, name):
    folder = tmp_path / name
    folder.mkdir()
    for file in (
        "kernel_block.solve_cases-380.py311.nbi",
        "kernel_block.solve_cases-380.py311.1.nbc",
        "kernel.integrate-113.py311.nbi",
        "kernel_lanes.lane_integrate-160.py311.1.nbc",
        "other_module.f-10.py311.nbi",  # not the kernel's: kept
    ):
        (folder / file).write_bytes(b"x")
    return folder, SimpleNamespace(_cache=SimpleNamespace(cache_path=str(folder)))


def test_a_cache_without_the_sources_digest_is_removed(tmp_path):
    folder, dispatcher = _cache_folder(tmp_path, "fresh")
    assert refresh(dispatcher)
    assert sorted(p.name for p in folder.iterdir()) == [
        "other_module.f-10.py311.nbi",
        STAMP,
    ]
    assert (folder / STAMP).read_text().strip() == sources_digest()


def test_a_cache_of_the_same_sources_is_kept(tmp_path):
    folder, dispatcher = _cache_folder(tmp_path, "same")
    (folder / STAMP).write_text(sources_digest() + "\n")
    assert not refresh(dispatcher)
    assert len(list(folder.glob("*.nb[ic]"))) == 5


def test_a_change_in_any_kernel_source_changes_the_digest(tmp_path, monkeypatch):
    before = sources_digest()
    for name in kernelcache.KERNEL_MODULES:
        copy = tmp_path / name
        copy.mkdir()
        for other in kernelcache.KERNEL_MODULES:
            text = (kernelcache._HERE / f"{other}.py").read_bytes()
            if other == name:
                text += b"\n# edited\n"
            (copy / f"{other}.py").write_bytes(text)
        monkeypatch.setattr(kernelcache, "_HERE", copy)
        assert sources_digest() != before, name
    monkeypatch.undo()
    assert sources_digest() == before


def test_an_unwritable_or_absent_cache_is_left_alone(tmp_path):
    assert not refresh(SimpleNamespace())  # no cache (caching off)
    missing = SimpleNamespace(
        _cache=SimpleNamespace(cache_path=str(tmp_path / "a" / "file"))
    )
    (tmp_path / "a").write_text("a file where the folder would be")
    assert not refresh(missing)


def test_the_kernel_has_a_cache_folder_with_the_digest():
    # the solves of the suite went through refresh: the stamp is that of the sources
    from parashock.forward.batch import compile_kernel

    compile_kernel()
    folder = Path(solve_cases._cache.cache_path)
    assert (folder / STAMP).read_text().strip() == sources_digest()
