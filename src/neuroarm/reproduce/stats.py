"""Statistics of the reproductions: mean ± std over runs and the Wilcoxon rank-sum test.

The rank-sum test is computed as the Mann–Whitney U test (the same test) with SciPy's exact
null distribution: with 5 runs per side a normal approximation is not trustworthy, and the
smallest attainable one-tailed p-value is 1/252 ≈ 0.004 (below the thesis's alpha of 0.01).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

ALPHA = 0.01


def mean_std(values) -> dict:
    v = np.asarray(values, np.float64)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "n": int(v.size),
            "values": [float(x) for x in v]}


def rank_sum(a, b, alternative: str = "less", alpha: float = ALPHA) -> dict:
    """Wilcoxon rank-sum test of ``a`` against ``b``; ``alternative="less"``: a is lower (one-tailed)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    res = stats.mannwhitneyu(a, b, alternative=alternative, method="exact")
    return {"test": "Wilcoxon rank-sum (Mann-Whitney U, exact)", "alternative": alternative,
            "U": float(res.statistic), "p": float(res.pvalue), "alpha": alpha, "significant": bool(res.pvalue < alpha)}


def describe(test: dict) -> str:
    tail = "two-tailed" if test["alternative"] == "two-sided" else "one-tailed"
    verdict = "significant" if test["significant"] else "not significant"
    return f"{tail} p = {test['p']:.4f} ({verdict} at α = {test['alpha']})"
