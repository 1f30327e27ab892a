"""ghv.plot: the five-panel figure set, written as PNG/SVG/PDF."""

import pytest

import ghv
from ghv.plot import PANELS

pytest.importorskip("matplotlib")


def test_plot_writes_png(nominal, tmp_path):
    p = tmp_path / "ascent.png"
    fig = ghv.plot([nominal], p)
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    panels = [ax for ax in fig.axes if ax.axison]
    assert len(panels) == 5
    assert [ax.get_ylabel() for ax in panels] == [label for _, _, label in PANELS]


def test_plot_overlays_with_labels_and_formats(nominal, tmp_path):
    fig = ghv.plot([nominal, nominal], tmp_path / "two.svg", labels=["a", "b"])
    assert (tmp_path / "two.svg").read_text().lstrip().startswith("<?xml")
    legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert legend == ["a", "b"]
    ghv.plot(nominal, tmp_path / "one.pdf")  # a single solution is fine too
    assert (tmp_path / "one.pdf").read_bytes()[:4] == b"%PDF"
    with pytest.raises(ValueError):
        ghv.plot([nominal], labels=["a", "b"])
    with pytest.raises(TypeError):
        ghv.plot([nominal, "not a solution"])
    with pytest.raises(ValueError):
        ghv.plot([])
