"""replay --plot: every screen gets its three plots, titles say what they show, a few cycles per panel,
raw and smoothed over the same span, legends off the data (checked on the matplotlib objects)."""

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from monitor.apps.simulate import write_simulation
from monitor.physics.scenario import Scenario
from replay.cli import main as replay_main
from replay.plot_signals import SPAN_S
from replay.plots import SignalCapture, figures
from replay.replay import replay

T0 = 1765000000.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory, model):
    path = tmp_path_factory.mktemp("rec") / "two.mcap"
    write_simulation(model, [Scenario(screen_id="ok", duration_s=30, seed=1, t0=T0),
                             Scenario(screen_id="bad", duration_s=30, seed=2, t0=T0, fault_group="B",
                                      fault_health=0.6, onset_s=5)], path)
    return path


@pytest.fixture(scope="module")
def figs(recording):
    capture = SignalCapture()
    result = replay([recording], on_block=capture.on_block, on_outputs=capture.on_outputs)
    assert [a.screen_id for a in result.alerts if a.active] == ["bad"]  # only the faulty screen alerted
    return dict(figures(result, capture))


def _titles(fig) -> list[str]:
    subs = [fig, *fig.subfigs]
    return [s.get_suptitle() for s in subs if s.get_suptitle()] + [ax.get_title() for ax in fig.get_axes()]


def test_every_screen_gets_three_plots_with_truthful_titles(figs):
    assert sorted(figs) == [f"{s}-{k}.png" for s in ("bad", "ok") for k in ("ellipses", "health", "signals")]
    assert figs["ok-health.png"].axes[0].get_title() == "ok: healthy at the end, no faulty group (model-based health 100%)"
    bad = figs["bad-health.png"].axes[0].get_title()
    assert bad.startswith("bad: spring group B (feed end) faulty at the end, health ")
    assert "(no alert)" in _titles(figs["ok-signals.png"])[0]
    assert "up to the first alert (alarm B at " in _titles(figs["bad-signals.png"])[0]


def test_signal_panels_show_a_few_cycles_raw_and_smoothed_over_the_same_span(figs):
    for name in ("ok-signals.png", "bad-signals.png"):
        panels = [ax for ax in figs[name].get_axes() if ax.get_xlabel() != "θz (µrad)"]
        assert len(panels) == 6
        for ax in panels:
            lo, hi = ax.get_xlim()
            assert SPAN_S - 0.01 < hi - lo < SPAN_S + 0.01  # about five cycles at 16 Hz
            raw, smooth = ax.get_lines()
            assert raw.get_xdata()[0] == smooth.get_xdata()[0] and raw.get_xdata()[-1] == smooth.get_xdata()[-1]


def test_ellipses_carry_their_slopes_and_health_shows_eq13(figs):
    for sid in ("ok", "bad"):
        beside = [t.get_text() for ax in figs[f"{sid}-signals.png"].get_axes() if ax.get_legend()
                  for t in ax.get_legend().get_texts()]
        assert sum("long axis, slope" in t for t in beside) == 2
        texts = [t.get_text() for ax in figs[f"{sid}-ellipses.png"].axes for t in ax.get_legend().get_texts()]
        assert sum("slope" in t for t in texts) == 4
        labels = [line.get_label() for line in figs[f"{sid}-health.png"].axes[0].get_lines()]
        assert "paper's Eq. 13 (for comparison)" in labels


def test_legends_sit_off_the_data(figs):
    for name, fig in figs.items():
        FigureCanvasAgg(fig).draw()
        legends = [ax.get_legend() for ax in fig.get_axes() if ax.get_legend()]
        legends += [leg for sub in [fig, *fig.subfigs] for leg in sub.legends]
        assert legends, name
        for leg in legends:
            box = leg.get_window_extent()
            assert not any(box.overlaps(ax.get_window_extent()) for ax in fig.get_axes()), name


def test_replay_plot_writes_png_files_for_a_healthy_screen_too(recording, tmp_path):
    out = tmp_path / "plots"
    assert replay_main([str(recording), "--plot", str(out), "--quiet"]) == 0
    sizes = {p.name: p.stat().st_size for p in out.glob("*.png")}
    assert {"ok-signals.png", "ok-health.png", "ok-ellipses.png", "bad-signals.png"} <= set(sizes)
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in out.glob("*.png"))
    assert min(sizes.values()) > 20_000  # drawn, not blank
