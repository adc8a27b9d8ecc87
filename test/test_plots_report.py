"""Figures (headless PNGs) and the Markdown report with its claim verdicts."""

from __future__ import annotations

import copy

import numpy as np
from matplotlib import image as mpimg

from usv_control.analysis import plots
from usv_control.analysis.metrics import compute_metrics
from usv_control.analysis.plots import decimate, plot_runs
from usv_control.analysis.report import evaluate_claims, format_number, write_report
from usv_control.analysis.runlog import RunLog

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BASE_FIGS = ("trajectory", "tracking", "errors", "velocities", "control")


def _log(name: str, T: float = 20.0, h: float = 1e-2, rate: float = 1.0, *,
         estimate: bool = False, truth: bool = True, spike: float = 0.0) -> RunLog:
    t = np.arange(0.0, T + h / 2, h)
    n = t.size
    th = 0.1 * t
    x_r = np.column_stack((0.1 + 2 * np.sin(th), 0.1 + 2 * (1 - np.cos(th)), th))
    x_r_dot = np.column_stack((0.2 * np.cos(th), 0.2 * np.sin(th), np.full(n, 0.1)))
    err = np.exp(-rate * t)[:, None] * np.array([[-0.1, -0.1, 0.05]])
    eta = x_r + err
    c, s = np.cos(th), np.sin(th)
    nu = np.column_stack((c * x_r_dot[:, 0] + s * x_r_dot[:, 1],
                          -s * x_r_dot[:, 0] + c * x_r_dot[:, 1], x_r_dot[:, 2]))
    tau = np.column_stack((1 + 0.1 * np.sin(t), 0.2 * np.cos(2 * t), 1.5 + 0.3 * np.sin(0.5 * t)))
    tau[0] += spike
    nan = np.full((n, 3), np.nan)
    f_u = np.column_stack((0.04 * np.sin(0.2 * t), -0.02 * np.cos(0.4 * t), 0.7 + 0 * t))
    f_hat = f_u + 0.1 * np.exp(-t)[:, None] if estimate else nan
    return RunLog(name=name, t=t, eta=eta, nu=nu, x_r=x_r, x_r_dot=x_r_dot,
                  x_r_ddot=np.zeros((n, 3)), tau=tau, error=err, surface=nan, f_hat=f_hat,
                  f_u=f_u if truth else nan, delta=nan)


def _check_png(path):
    assert path.exists()
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    assert float(np.var(img[..., :3])) > 1e-3, f"{path.name} looks blank"


# --- plots ---------------------------------------------------------------------------------

def test_plot_runs_writes_all_figures(tmp_path):
    logs = [_log("rbf_ftfosmc", rate=3.0, estimate=True), _log("afntsmc", rate=0.5),
            _log("nftsmc", rate=1.0, spike=500.0)]
    paths = plot_runs(logs, tmp_path / "figs", prefix="p_")
    names = [p.name for p in paths]
    assert names == [f"p_{n}.png" for n in (*BASE_FIGS, "uncertainty")]
    for p in paths:
        _check_png(p)


def test_plot_runs_skips_uncertainty_without_estimates(tmp_path):
    paths = plot_runs([_log("afntsmc"), _log("nftsmc")], tmp_path)
    assert [p.stem for p in paths] == list(BASE_FIGS)
    assert not (tmp_path / "uncertainty.png").exists()
    for p in paths:
        _check_png(p)


def test_plot_runs_estimate_without_ground_truth(tmp_path):
    paths = plot_runs([_log("bag", estimate=True, truth=False)], tmp_path)
    assert paths[-1].name == "uncertainty.png"
    _check_png(paths[-1])


def test_decimate_keeps_extremes_and_dense_start():
    t = np.arange(0.0, 63.0, 1e-3)
    y = np.sin(t)
    y[40000] = 50.0  # a single-sample spike late in the run
    td, yd = decimate(t, y, max_points=5000)
    assert td.size <= 5010
    assert np.all(np.diff(td) > 0)
    assert yd.max() == 50.0
    assert np.sum(td <= 10.0) >= 2000  # half the budget on the first 10 s


def test_plot_runs_decimates_large_logs(tmp_path, monkeypatch):
    """63 s at 1 kHz (63 001 samples) per run: every drawn line stays within the point budget,
    yet keeps the budget's worth of detail (the timing is in bench/bench_core.py)."""
    logs = [_log(n, T=63.0, h=1e-3, estimate=(n == "rbf_ftfosmc"))
            for n in ("rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc")]
    figures = {}
    save = plots.save_figure

    def keep(fig, path):
        figures[path.stem] = fig
        return save(fig, path)

    monkeypatch.setattr(plots, "save_figure", keep)
    paths = plot_runs(logs, tmp_path)
    assert [p.stem for p in paths] == [*BASE_FIGS, "uncertainty"]
    n = logs[0].t.size
    sizes = {name: [np.size(line.get_xdata()) for ax in fig.axes for line in ax.get_lines()
                    if np.size(line.get_xdata()) > 1] for name, fig in figures.items()}
    for name, drawn in sizes.items():
        assert drawn, name
        assert max(drawn) <= plots.MAX_POINTS + 4, (name, max(drawn))  # budget + bucket ends
    # decimated, not thinned out: a full-run line keeps one point per bucket at least (a
    # constant one has min = max in every bucket), the busy ones close to the whole budget
    for name in ("tracking", "velocities", "control", "uncertainty"):
        assert min(sizes[name]) >= plots.MAX_POINTS // 2 - 20, (name, min(sizes[name]))
        assert max(sizes[name]) >= 0.9 * plots.MAX_POINTS, (name, max(sizes[name]))
    assert n > 10 * plots.MAX_POINTS
    assert sum(map(sum, sizes.values())) < 0.1 * n * sum(map(len, sizes.values()))
    _check_png(tmp_path / "errors.png")


# --- report --------------------------------------------------------------------------------

def _metrics(ts_rbf=0.4, ts_a=6.0, ts_n=5.0, tv=(10.0, 20.0, 30.0), rel=(0.05, 0.05, 0.05),
             rmse_pos=0.001, rmse_psi=0.002):
    def run(ts, tvv, est):
        m = {"settling_time_s": ts, "rmse_position_m": rmse_pos, "rmse_heading_rad": rmse_psi,
             "iae_position": 0.123456, "max_abs_tau": [1.0, 2.0, 3.0],
             "tau_total_variation": [tvv, tvv, tvv], "tau_total_variation_after_5s":
             [tvv / 3] * 3, "tau_hf_share": [0.1, 0.1, 0.1], "control_energy": 12345.678,
             "position_band_m": 0.01}
        if est is not None:
            m["estimation_rmse"] = [0.001, 0.002, 0.003]
            m["estimation_rmse_relative"] = list(est)
        return m
    return {"rbf_ftfosmc": run(ts_rbf, tv[0], rel), "afntsmc": run(ts_a, tv[1], None),
            "nftsmc": run(ts_n, tv[2], None)}


BOUND = {"reaching": 2.86, "sliding": 13.0, "total": 15.86, "rbf_eq47_per_phi": 5.217}


def _verdicts(metrics, bound=BOUND):
    return [c.verdict for c in evaluate_claims(metrics, bound)]


def test_claims_all_supported():
    assert _verdicts(_metrics()) == ["SUPPORTED"] * 5


def test_claim_limit_and_faster_flip():
    v = _verdicts(_metrics(ts_rbf=1.7))
    assert v[0] == "NOT SUPPORTED" and v[1] == "SUPPORTED"
    claims = evaluate_claims(_metrics(ts_rbf=1.7), BOUND)
    assert "1.7" in claims[0].reason and "15.86" in claims[0].reason
    v = _verdicts(_metrics(ts_rbf=5.5))  # slower than nftsmc (5.0), faster than afntsmc
    assert v[1] == "NOT SUPPORTED"
    assert "nftsmc" in evaluate_claims(_metrics(ts_rbf=5.5), BOUND)[1].reason
    # a baseline that never settles counts as slower
    assert _verdicts(_metrics(ts_rbf=3.0, ts_a=None))[1] == "SUPPORTED"
    # the proposed controller never settles
    v = _verdicts(_metrics(ts_rbf=None))
    assert v[0] == "NOT SUPPORTED" and v[1] == "NOT SUPPORTED"


def test_claim_chattering_levels():
    assert _verdicts(_metrics(tv=(10, 20, 30)))[2] == "SUPPORTED"
    assert _verdicts(_metrics(tv=(25, 20, 30)))[2] == "PARTLY SUPPORTED"
    assert _verdicts(_metrics(tv=(35, 20, 30)))[2] == "NOT SUPPORTED"


def test_claim_estimation_levels_and_absent():
    assert _verdicts(_metrics(rel=(0.05, 0.5, 0.05)))[3] == "PARTLY SUPPORTED"
    assert _verdicts(_metrics(rel=(0.5, 0.5, 0.5)))[3] == "NOT SUPPORTED"
    assert _verdicts(_metrics(rel=(0.05, None, 0.05)))[3] == "PARTLY SUPPORTED"
    assert _verdicts(_metrics(rel=None))[3] == "NOT TESTABLE"


def test_claim_tracking():
    assert _verdicts(_metrics(rmse_pos=0.02))[4] == "NOT SUPPORTED"
    assert _verdicts(_metrics(rmse_psi=0.02))[4] == "NOT SUPPORTED"


def test_claims_missing_runs():
    m = _metrics()
    del m["nftsmc"]
    claims = evaluate_claims(m, BOUND)
    assert claims[0].verdict == "SUPPORTED"
    assert claims[1].verdict == "NOT TESTABLE" and "nftsmc" in claims[1].reason
    assert claims[2].verdict == "NOT TESTABLE"
    claims = evaluate_claims({"afntsmc": m["afntsmc"]}, {})
    assert all(c.verdict == "NOT TESTABLE" for c in claims)
    assert "rbf_ftfosmc" in claims[0].reason


def test_write_report(tmp_path):
    metrics = _metrics(ts_a=None)
    metrics["ftfosmc"] = copy.deepcopy(metrics["afntsmc"])
    figs = [tmp_path / "figs" / "trajectory.png", tmp_path / "figs" / "control.png"]
    out = tmp_path / "report.md"
    text = write_report(out, metrics, BOUND, figs, {"duration_s": 63.0, "h": 0.001},
                        notes=["first note", "second note"])
    assert out.read_text(encoding="utf-8") == text
    rows = [ln for ln in text.splitlines() if ln.startswith("| `")]
    assert len(rows) == 4
    for name in metrics:
        assert sum(f"| `{name}` |" in r for r in rows) == 1
    afn = next(r for r in rows if "`afntsmc`" in r)
    assert "never" in afn and "–" in afn  # not settled; no estimation
    rbf = next(r for r in rows if "`rbf_ftfosmc`" in r)
    assert "0.001 / 0.002 / 0.003" in rbf and "1.235e+04" in rbf
    assert "![trajectory](figs/trajectory.png)" in text
    assert "![control](figs/control.png)" in text
    assert "15.86" in text and "rbf_eq47_per_phi" in text
    assert '"duration_s": 63.0' in text
    assert "- first note" in text and "- second note" in text
    claim_lines = [ln for ln in text.splitlines() if ln.startswith("- **")]
    assert len(claim_lines) == 5
    assert all(" — " in ln and ":" in ln for ln in claim_lines)


def test_report_from_computed_metrics(tmp_path):
    logs = [_log("rbf_ftfosmc", rate=3.0, estimate=True), _log("afntsmc", rate=0.5),
            _log("nftsmc", rate=1.0)]
    metrics = {log.name: compute_metrics(log) for log in logs}
    text = write_report(tmp_path / "r.md", metrics, BOUND, [], {})
    claims = evaluate_claims(metrics, BOUND)
    assert claims[1].verdict == "SUPPORTED"  # rate 3 settles first
    assert claims[3].verdict == "SUPPORTED"  # estimate error decays to ~0
    assert claims[4].verdict == "SUPPORTED"
    assert claims[0].verdict == "NOT SUPPORTED"  # ln(10√2)/3 ≈ 0.88 s > 0.55 s
    assert claims[2].verdict == "NOT SUPPORTED"  # identical τ: not lower than any baseline
    assert "NOT TESTABLE" not in text.split("## Claims")[1].split("## ")[0]


def test_format_number():
    assert format_number(None) == "–"
    assert format_number(float("nan")) == "–"
    assert format_number(3) == "3"
    assert format_number(0.0) == "0"
    assert format_number(15.856) == "15.86"
    assert format_number(1.3e4) == "1.3e+04"
    assert format_number(2.5e-5) == "2.500e-05"
