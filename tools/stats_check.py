"""Reference values for the unit tests of src/eval/stats (a developer check,
not needed by the tests): `pip install scipy numpy; python3 tools/stats_check.py`.
Each printed number is pinned in a Rust test; change both together."""
import numpy as np
from scipy import stats

# Benjamini-Hochberg (multiple.rs).
print("BH", stats.false_discovery_control([0.04, 0.5, 0.01, 0.03, 0.02]))
print("BH step-up", stats.false_discovery_control([0.045, 0.01, 0.04]))

# Welch TOST with margin 2 (power.rs): a vs b.
a = np.array([10.0, 12.0, 11.0, 13.0, 14.0])
b = np.array([9.0, 11.0, 10.0, 10.0, 12.0])
va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
se = np.sqrt(va + vb)
df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
d = a.mean() - b.mean()
delta = 2.0
p_lower = stats.t.sf((d + delta) / se, df)
p_upper = stats.t.cdf((d - delta) / se, df)
print("Welch d se df", d, se, df)
print("TOST p_lower p_upper p", p_lower, p_upper, max(p_lower, p_upper))
# Same two-sided Welch t test as scipy's for the same data.
print("welch ttest", stats.ttest_ind(a, b, equal_var=False))
# Equivalence of two near-identical groups with margin 3.
c = np.array([10.0, 11.0, 12.0, 10.5, 11.5])
e = np.array([10.2, 11.1, 11.8, 10.9, 11.4])
vc, ve = c.var(ddof=1) / 5, e.var(ddof=1) / 5
se2 = np.sqrt(vc + ve); df2 = (vc + ve) ** 2 / (vc**2 / 4 + ve**2 / 4); d2 = c.mean() - e.mean()
print("TOST2", max(stats.t.sf((d2 + 3) / se2, df2), stats.t.cdf((d2 - 3) / se2, df2)))

# Minimum detectable effect, 5 vs 5, pooled SD of a and b (power.rs).
sp = np.sqrt(((len(a) - 1) * a.var(ddof=1) + (len(b) - 1) * b.var(ddof=1)) / (len(a) + len(b) - 2))
nu = len(a) + len(b) - 2
mult = stats.t.ppf(0.975, nu) + stats.t.ppf(0.8, nu)
print("pooled sd", sp, "multiplier", mult, "MDE", mult * sp * np.sqrt(1 / 5 + 1 / 5))
# Exact power of the two-sided t test at that effect (noncentral t), for the caveat.
ncp = mult
crit = stats.t.ppf(0.975, nu)
power = stats.nct.sf(crit, nu, ncp) + stats.nct.cdf(-crit, nu, ncp)
print("noncentral-t power at the MDE (5 vs 5)", power)
from scipy.optimize import brentq
exact = brentq(lambda k: stats.nct.sf(crit, nu, k) + stats.nct.cdf(-crit, nu, k) - 0.8, 0.5, 10)
print("exact noncentral multiplier (5 vs 5)", exact)

# Probability of improvement = Mann-Whitney U / (n m) (robust.rs).
u = stats.mannwhitneyu([3.0, 5.0, 5.0], [1.0, 5.0], alternative="greater").statistic
print("PoI", u / 6)
print("trim_mean n=8", stats.trim_mean([8, 1, 7, 2, 6, 3, 5, 40], 0.25), "n=5 (scipy trims 1)", stats.trim_mean([1, 2, 3, 10, 100], 0.25))
