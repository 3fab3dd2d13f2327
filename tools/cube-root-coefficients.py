# tools/cube-root-coefficients.py [DEGREE]: coefficients of core/cube_root.hpp (DEGREE 5).
# Coefficients of p(m) ~ m^(1/3) on [0.5, 1]: the polynomial of degree D through the D+1 Chebyshev
# nodes of the interval (near-minimax), expanded in powers of m. Exact rational arithmetic on the
# nodes' values (Python's float cube roots refined by one Newton step in Fraction), printed as doubles.
from fractions import Fraction as F
import math, sys
D = int(sys.argv[1]) if len(sys.argv) > 1 else 6
nodes = [0.75 + 0.25 * math.cos((2 * k + 1) * math.pi / (2 * (D + 1))) for k in range(D + 1)]
xs = [F(x) for x in nodes]
def croot(x):  # Fraction close to x^(1/3): two Newton steps from the float root
    y = F(float(x) ** (1.0 / 3.0))
    for _ in range(2):
        y = y - (y ** 3 - x) / (3 * y * y)
    return y
ys = [croot(x) for x in xs]
# Lagrange basis expanded to monomials, exactly.
coef = [F(0)] * (D + 1)
for i in range(D + 1):
    basis = [F(1)]
    denom = F(1)
    for j in range(D + 1):
        if j == i: continue
        basis = [F(0)] + basis  # multiply by m
        for k in range(len(basis) - 1):
            basis[k] -= xs[j] * basis[k + 1]
        denom *= xs[i] - xs[j]
    for k in range(D + 1):
        coef[k] += ys[i] * basis[k] / denom
c = [float(v) for v in coef]
worst = 0.0
for n in range(100001):
    m = 0.5 + 0.5 * n / 100000
    p = 0.0
    for v in reversed(c): p = p * m + v
    worst = max(worst, abs(p / m ** (1.0 / 3.0) - 1.0))
print("degree", D, "max relative error", worst)
for k, v in enumerate(c): print(f"c{k} = {v!r}")
