"""mjx_ctrl.gc_thresholds: the collector's thresholds raised, never lowered, restored; the CLI raises them."""

import gc

import pytest

from mjx_ctrl import cli, gc_thresholds


@pytest.fixture
def defaults():
    old = gc.get_threshold()
    gc.set_threshold(700, 10, 10)
    yield
    gc.set_threshold(*old)


def test_raise_never_lowers_and_returns_the_previous(defaults):
    assert gc_thresholds.raise_thresholds() == (700, 10, 10)
    assert gc.get_threshold() == gc_thresholds.TRACING
    gc.set_threshold(500_000, 5, 1000)
    assert gc_thresholds.raise_thresholds() == (500_000, 5, 1000)
    assert gc.get_threshold() == (500_000, 50, 1000)


def test_fewer_collections_restores(defaults):
    with gc_thresholds.fewer_collections((20_000, 20, 20)):
        assert gc.get_threshold() == (20_000, 20, 20)
    assert gc.get_threshold() == (700, 10, 10)
    with pytest.raises(RuntimeError):
        with gc_thresholds.fewer_collections():
            raise RuntimeError
    assert gc.get_threshold() == (700, 10, 10)


def test_switched_off_collector_stays_off(defaults):
    gc.set_threshold(0)
    assert gc_thresholds.raise_thresholds()[0] == 0 and gc.get_threshold()[0] == 0


@pytest.mark.parametrize("bad", [(1, 2), (100, 0, 5), (100, -1, 5)])
def test_bad_thresholds_name_the_field(defaults, bad):
    with pytest.raises(ValueError, match="thresholds"):
        gc_thresholds.raise_thresholds(bad)
    assert gc.get_threshold() == (700, 10, 10)


def test_the_cli_raises_them(defaults):
    with pytest.raises(SystemExit):
        cli.main(["demo", "--help"])
    assert gc.get_threshold() == gc_thresholds.TRACING
