"""What the figures and tables say: markdown tables print blanks for missing cells, floats to
the project's significant digits, and carry their caption; sweep titles name what is plotted
and take the held factors from the campaign's run tables (never typed); labels of a crowded
scatter do not overlap and lie by their own points; Figure 12 draws the seeds' error bars; the
bench figure ticks every size measured and says what its two-process line counts."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from dem.study import campaign, findings as study  # noqa: E402
from dem.faces import plot
from dem.faces.figures import markdown, save_table  # noqa: E402


def _cells(md: str) -> list:
    """The body cells of a pipe table, row by row."""
    body = [line for line in md.splitlines() if line.startswith("|")][2:]
    return [[c.strip() for c in line.strip("|").split("|")] for line in body]


def test_markdown_prints_blanks_for_nan_na_and_none():
    df = pd.DataFrame({"f": [1.5, np.nan], "flag": pd.array([True, pd.NA], dtype="boolean"),
                       "obj": ["x", None], "n": pd.array([3, pd.NA], dtype="Int64"),
                       "np": [np.float32(2.0), np.float64("nan")]}, index=pd.Index(["a", "b"], name="row"))
    md = markdown(df)
    assert _cells(md) == [["a", "1.5", "True", "x", "3", "2"], ["b", "", "", "", "", ""]]
    for word in ("nan", "NaN", "<NA>", "None"):
        assert word not in md


def test_markdown_keeps_strings_ints_and_the_index_as_they_are():
    df = pd.DataFrame({"s": ["nan-free", ""], "i": [0, 7]}, index=pd.Index([0.05, 0.1], name="dt"))
    assert _cells(markdown(df)) == [["0.05", "nan-free", "0"], ["0.1", "", "7"]]


def test_floats_are_written_to_the_significant_digits_of_the_rule(tmp_path):
    from dem.faces.digits import SIGNIFICANT, rounded
    assert SIGNIFICANT == 4
    df = pd.DataFrame({"c": [-168.00340095, -168.00337517], "p": [4.7e-12, 0.0019234], "n": [3, 4]},
                      index=pd.Index([0.6, 0.7], name="cut"))
    assert _cells(markdown(df)) == [["0.6", "-168", "4.7e-12", "3"], ["0.7", "-168", "0.001923", "4"]]
    save_table(df, "t", tmp_path)
    assert (tmp_path / "t.csv").read_text().splitlines()[1:] == ["0.6,-168.0,4.7e-12,3", "0.7,-168.0,0.001923,4"]
    assert rounded(np.array([12202.0, -0.0, np.nan])).tolist()[:2] == [12200.0, 0.0]
    assert rounded(155.777) == 155.8 and rounded(7) == 7 and rounded("x") == "x"


def test_a_caption_comes_above_the_table_and_lands_in_the_file(tmp_path):
    df = pd.DataFrame({"eta": [1.0]})
    md = markdown(df, caption="Table 5: η at cut size 0.7 mm")
    assert md.splitlines()[:2] == ["Table 5: η at cut size 0.7 mm", ""]
    assert md.splitlines()[2].startswith("| ")
    save_table(df, "t", tmp_path, caption="Table 5: η at cut size 0.7 mm")
    assert (tmp_path / "t.md").read_text() == md + "\n"
    assert markdown(df) == "\n".join(md.splitlines()[2:])       # no caption: the table alone


def test_design_table_names_its_cut_size_and_leaves_the_sd_of_one_seed_blank():
    reps = np.arange(16, dtype=float)[:, None] + 10.0
    table = study.design_table(reps, 0.7e-3)
    assert {"dem_eta_0.7mm", "dem_eta_0.7mm_sd", "paper_eta"} <= set(table.columns)
    assert table["dem_eta_0.7mm_sd"].isna().all()
    sd_cell = 1 + table.columns.get_loc("dem_eta_0.7mm_sd")               # the index comes first
    assert all(row[sd_cell] == "" for row in _cells(markdown(table)))
    assert study.design_table(np.c_[reps, reps + 2.0], 0.6e-3)["dem_eta_0.6mm_sd"].round(6).eq(round(np.sqrt(2), 6)).all()


def test_design_table_counts_the_seeds_that_did_not_finish():
    reps = np.c_[np.arange(16.0) + 10.0, np.arange(16.0) + 11.0]
    reps[3, 1] = np.nan                                   # run 4, second seed: unfinished
    table = study.design_table(reps, 0.7e-3)
    assert table["unfinished"].tolist() == [0, 0, 0, 1] + [0] * 12
    assert np.isnan(table["dem_eta_0.7mm"].iloc[3]) and table["seeds"].eq(2).all()


@pytest.mark.parametrize("factor", list(campaign.SWEEPS))
def test_held_factors_come_from_the_campaign_tables(factor, monkeypatch):
    levels, *fixed = campaign.SWEEPS[factor]
    held = [(f, v) for f, v in zip(("frequency", "amplitude", "angle"), fixed) if f != factor]
    text = plot.held_fixed(factor)
    for f, v in held:
        assert f"{f} {plot.value_text(f, v)}" in text
    assert factor not in text
    # change the table: the title follows it
    changed = dict(campaign.SWEEPS)
    changed[factor] = (levels, *[None if v is None else v + 1.0 for v in fixed])
    monkeypatch.setattr(campaign, "SWEEPS", changed)
    for f, v in held:
        assert f"{f} {plot.value_text(f, v + 1.0)}" in plot.held_fixed(factor)


def test_sweep_titles_say_what_is_plotted_and_held():
    assert plot.sweep_title("single_factor", "frequency") == \
        "Figure 4: η against vibration frequency (amplitude 2 mm, angle 45°)"
    assert plot.sweep_title("validation", "angle", code="LIGGGHTS 3.8") == \
        "Figure 11: this engine against LIGGGHTS 3.8: η against vibration direction angle (frequency 20 Hz, amplitude 2 mm)"
    assert "LIGGGHTS 3.8 and measurements" in plot.sweep_title("validation", "amplitude", True, "LIGGGHTS 3.8")
    assert plot.method_note("quick", [0, 1], "residence") == "DEM at the quick fidelity, seeds 0, 1; t of Eq. 10: residence"
    with pytest.raises(ValueError, match="conditions"):
        plot.held_fixed("frequency", "table3")


def test_placed_labels_of_a_crowded_scatter_do_not_overlap():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 1, 14), rng.uniform(0, 1, 14)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter(x, y)
    ax.set(xlim=(-0.3, 1.3), ylim=(-0.3, 1.3))
    fig.canvas.draw()
    labels = plot.place_labels(ax, x, y, [f"label number {k}" for k in range(14)])
    r = fig.canvas.get_renderer()
    boxes = [a.get_window_extent(r) for a in labels]
    assert len(boxes) == 14
    assert not any(boxes[i].overlaps(boxes[j]) for i in range(14) for j in range(i))
    plt.close(fig)


def test_a_label_lies_clearly_nearer_its_own_point_than_a_neighbour():
    """A neighbour just left of the labelled point: the label goes where the neighbour is
    farther from it than its own point by ``LABEL_MARGIN`` (Figure A1(b)'s "dt = 0.3 T_R")."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter([0.5, 0.45], [0.5, 0.52])
    ax.set(xlim=(0, 1), ylim=(0, 1))
    fig.canvas.draw()
    [label] = plot.place_labels(ax, [0.5], [0.5], ["dt = 0.3 T_R"], avoid=[[0.45, 0.52]])
    box = label.get_window_extent(fig.canvas.get_renderer())
    own, other = ax.transData.transform([[0.5, 0.5], [0.45, 0.52]])
    assert plot._gap(box, other) >= plot._gap(box, own) + plot.LABEL_MARGIN * fig.dpi / 72
    plt.close(fig)


def test_figure_12_draws_the_seeds_error_bars():
    from dem.study import orthogonal
    base = np.arange(16.0) + 100.0
    replicates = np.c_[base, base + 2.0]                  # seed 1 two above seed 0 everywhere
    levels = study.level_table(orthogonal.range_analysis(orthogonal.L16, replicates.mean(axis=1)), replicates)
    assert np.allclose(levels.dem_k_sd, np.sqrt(2.0))     # sd of (k, k + 2)
    assert np.allclose(levels.dem_k_relative_sd, np.sqrt(2.0) / levels.groupby("factor").dem_k.transform("mean"))
    fig = plot.levels(levels)
    bars = [c for ax in fig.axes for c in ax.containers if getattr(c, "has_yerr", False)]
    assert len(bars) == 3                                 # one per factor
    assert "± 1 sd of k over the seeds" in " ".join(fig.axes[0].get_legend_handles_labels()[1])
    plt.close(fig)


def test_the_bench_figure_ticks_every_size_and_says_what_two_processes_count():
    rows = [{"n": n, "core": 4e6, "threads_2": 6e6, "settle_2": 7.5e6} for n in (2000, 8000, 32000, 128000)]
    fig = plot.bench(rows)
    ax = fig.axes[0]
    assert list(ax.get_xticks()) == [2000, 8000, 32000, 128000]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["2 000", "8 000", "32 000", "128 000"]
    labels = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "2 processes: their sum" in labels
    assert "settle bed" not in " ".join(t.get_text() for t in fig.texts).lower()
    plt.close(fig)


def test_the_bench_figure_draws_the_shallow_and_the_deep_bed_in_panels_of_their_own():
    rows = [{"n": n, "deep": deep, "depth": 3e-3 if not deep else 12e-3, "core": 4e6 + deep * 1e6}
            for deep in (False, True) for n in (8000, 32000)]
    fig = plot.bench(rows)
    assert [ax.get_title() for ax in fig.axes] == ["shallow bed, 3 mm", "deep bed, 12 mm"]
    for ax, rate in zip(fig.axes, (4.0, 5.0)):
        assert list(ax.get_xticks()) == [8000, 32000]
        assert [list(line.get_ydata()) for line in ax.get_lines()] == [[rate, rate]]
    plt.close(fig)


def test_a_sweeps_legend_says_how_many_seeds_each_mean_rests_on():
    from dem.faces.plot import seed_counts
    assert seed_counts("frequency", [15, 20, 25], [3, 3, 3]) == "mean ± 1 sd of 3 seeds"
    assert seed_counts("frequency", [15, 20, 25, 30], [2, 6, 3, 3]) == "mean ± 1 sd of 3 seeds (2 at 15 Hz, 6 at 20 Hz)"
    assert seed_counts("amplitude", [1.5, 2, 4], [1, 3, 1]) == "one seed (mean ± 1 sd of 3 at 2 mm)"
