"""Monte Carlo campaigns from Python: ``ghv.campaign`` and ``CampaignResult``.

The runs are those of ``ghv campaign``: run ``id`` draws its dispersions from its own seed
(derived from the campaign seed and the id only), so a run's record is the same whether it was
flown on the Rust thread pool or in a worker of any ``concurrent.futures.Executor`` (a
``ProcessPoolExecutor``, a Dask ``distributed.Client(...).get_executor()``), in any order. The
one field that differs between two flights of a run is ``max_cycle_ms`` (a wall time).
"""

import json
import sys

from ghv import _ghv

__all__ = ["CampaignResult", "campaign", "run_chunk"]

# Runs per executor task: small enough to spread over a cluster's workers, large enough that the
# nominal plan (planned once per worker process and spec) and the task overhead are amortized.
_MAX_CHUNK = 25


def run_chunk(text, seed, ids):
    """Flies runs ``ids`` of the campaign spec ``text`` under ``seed`` on one thread and returns
    their ``runs.jsonl`` lines. Module level (ghv._campaign.run_chunk) so that executors can pickle it."""
    return _ghv._campaign_runs(text, seed, list(ids), 1, False)


def _chunks(ids, size):
    return [ids[i : i + size] for i in range(0, len(ids), size)]


class CampaignResult:
    """The records and summary of a campaign.

    ``records`` is the list of run records (dicts, keys as in ``runs.jsonl``), in id order;
    ``runs`` is the same as a pandas DataFrame when pandas is installed (``draws`` flattened
    into ``draws.<key>`` columns), else the list; ``summary`` is the ``summary.json`` dict;
    ``failed`` the records (or rows) of the runs that missed the targets.
    """

    def __init__(self, text, info, seed, records):
        self._text = text
        self._info = info
        self.seed = seed
        self.records = sorted(records, key=lambda r: r["id"])
        lines = [json.dumps(r) for r in self.records]
        self.summary = json.loads(_ghv._campaign_summary(seed, lines))

    @staticmethod
    def _frame(records):
        try:
            import pandas as pd
        except ImportError:
            return list(records)
        return pd.json_normalize(list(records), sep=".")

    @property
    def runs(self):
        """The run records: a pandas DataFrame if pandas is installed, else a list of dicts."""
        return self._frame(self.records)

    @property
    def failed(self):
        """The runs that did not meet the targets (same type as ``runs``)."""
        return self._frame([r for r in self.records if not r["targets_met"]])

    def rerun(self, id):
        """Flies run ``id`` alone and returns its record (equal to its record here but for
        ``max_cycle_ms``)."""
        (line,) = _ghv._campaign_runs(self._text, self.seed, [int(id)], 1, False)
        return json.loads(line)

    def plot(self, path):
        """Writes a figure to ``path``: the final-weight histogram and the terminal errors of
        every completed run as fractions of their tolerances (scatter, failed runs marked)."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        tol = self._info["tolerance"]
        done = [r for r in self.records if r["final_weight_lb"] is not None]
        ok = [r for r in done if r["targets_met"]]
        bad = [r for r in done if not r["targets_met"]]
        fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
        ax[0].hist([r["final_weight_lb"] for r in done], bins=40, color="tab:blue")
        ax[0].set_xlabel("final weight (lb)")
        ax[0].set_ylabel("runs")
        s = self.summary
        ax[0].set_title(
            f"{s['successes']}/{s['runs']} on target, 90 % lower bound "
            f"{100 * s['success_lower_90']:.2f} %"
        )
        pairs = [
            ("altitude_error_ft", "altitude_ft", "flight_path_error_deg", "flight_path_deg"),
            ("inclination_error_deg", "inclination_deg", "speed_error_ft_s", "speed_ft_s"),
        ]
        for a, (kx, tx, ky, ty) in zip(ax[1:], pairs):
            for group, style in ((ok, dict(s=6, c="tab:blue")), (bad, dict(s=24, c="tab:red", marker="x"))):
                a.scatter(
                    [r[kx] / tol[tx] for r in group],
                    [r[ky] / tol[ty] for r in group],
                    label="missed" if group is bad else "met",
                    **style,
                )
            a.plot([-1, 1, 1, -1, -1], [-1, -1, 1, 1, -1], "k--", lw=0.8)
            a.set_xlabel(f"{kx} / {tol[tx]:g}")
            a.set_ylabel(f"{ky} / {tol[ty]:g}")
            a.set_aspect("equal", adjustable="datalim")
            a.legend(loc="upper right", fontsize=8)
        name = self._info.get("name") or "campaign"
        fig.suptitle(f"ghv campaign: {name} (seed {self.seed})")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    def __len__(self):
        return len(self.records)

    def __repr__(self):
        s = self.summary
        return (
            f"<ghv.CampaignResult {s['runs']} runs, seed {s['seed']}: {s['successes']} on target "
            f"({100 * s['success_rate']:.2f} %, 90 % lower bound {100 * s['success_lower_90']:.3f} %)>"
        )


def campaign(spec, *, runs=None, seed=None, executor=None, progress=True):
    """Runs a Monte Carlo campaign (``ghv campaign``) and returns a ``CampaignResult``.

    ``spec`` is a campaign spec: a path or TOML text (a scenario plus ``[campaign]`` and
    ``[dispersions]``). ``runs`` and ``seed`` override its ``[campaign]`` values. Without an
    executor the runs fly on the Rust thread pool (``[campaign] threads``, 0: all cores); with
    any ``concurrent.futures.Executor`` the run ids are submitted in chunks to
    :func:`run_chunk` and gathered. ``progress`` prints a count on stderr. The records are the
    same whatever the executor.
    """
    text, info = _ghv._campaign_spec(spec)
    n = info["runs"] if runs is None else int(runs)
    seed = info["seed"] if seed is None else int(seed)
    if not 1 <= n <= 10_000_000:
        raise ValueError(f"runs must be in [1, 10000000], not {n}")
    if seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, not {seed}")
    ids = list(range(n))
    if executor is None:
        lines = _ghv._campaign_runs(text, seed, ids, info["threads"], bool(progress))
    else:
        size = max(1, min(_MAX_CHUNK, -(-n // 16)))
        futures = [executor.submit(run_chunk, text, seed, c) for c in _chunks(ids, size)]
        lines, done = [], 0
        for f in futures:
            part = f.result()
            lines.extend(part)
            done += len(part)
            if progress:
                print(f"\rghv.campaign: {done}/{n} runs", end="", file=sys.stderr, flush=True)
        if progress:
            print(file=sys.stderr)
    return CampaignResult(text, info, seed, [json.loads(line) for line in lines])
