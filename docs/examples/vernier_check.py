#!/usr/bin/env python3
"""Numerical check of docs/calibration.md §11 (two-gear vernier): unique range, period tolerance,
combined error. Standard library only; fixed seeds.  Usage: python3 docs/examples/vernier_check.py"""
import math
import random

NH, N1, N2 = 40, 28, 29
R1, R2 = NH / N1, NH / N2
U = 360.0 * N1 * N2 / NH


def absolute(psi1, psi2):
    """θ from the two gear angles: m = round(D), k1 = -m·N1⁻¹ mod N2, θ1 = (360·k1 + ψ1)/r1."""
    d = (N1 * psi1 - N2 * psi2) / 360.0
    m = round(d)
    k1 = (-m * pow(N1, -1, N2)) % N2
    theta1 = (360.0 * k1 + psi1) / R1
    if theta1 >= U / 2:
        theta1 -= U
    k2 = round((theta1 * R2 - psi2) / 360.0)
    return theta1, (360.0 * k2 + psi2) / R2


def wrong_periods(errors, margin, seed, n=200_000):
    rng = random.Random(seed)
    bad = 0
    for _ in range(n):
        theta = rng.uniform(-U / 2 + margin, U / 2 - margin)
        e1, e2 = errors(rng)
        t1, _ = absolute((theta * R1 + e1) % 360.0, (theta * R2 + e2) % 360.0)
        bad += abs(t1 - theta) > 5.0
    return bad


def main():
    tol = 180.0 / (N1 + N2)
    print(f"unique range U = {U:.0f} deg; per-channel tolerance 180/(N1+N2) = {tol:.3f} deg of gear angle")
    print("wrong periods, |e| <= 3.15 deg, 10 deg from the ends:",
          wrong_periods(lambda r: (r.uniform(-3.15, 3.15), r.uniform(-3.15, 3.15)), 10.0, 8))
    print("wrong periods, e1 = +3.3, e2 = -3.3 deg:", wrong_periods(lambda r: (3.3, -3.3), 10.0, 9))
    rng = random.Random(9)
    sigma, sq, sq1, n = 0.05, 0.0, 0.0, 100_000
    w1 = R1 ** 2 / (R1 ** 2 + R2 ** 2)
    for _ in range(n):
        theta = rng.uniform(-900.0, 900.0)
        t1, t2 = absolute((theta * R1 + rng.gauss(0, sigma)) % 360.0, (theta * R2 + rng.gauss(0, sigma)) % 360.0)
        sq += (w1 * t1 + (1 - w1) * t2 - theta) ** 2
        sq1 += (t1 - theta) ** 2
    print(f"sigma {sigma} deg per gear: combined rms {math.sqrt(sq / n):.4f} deg "
          f"(predicted {sigma / math.sqrt(R1 ** 2 + R2 ** 2):.4f}), gear 1 alone {math.sqrt(sq1 / n):.4f}")


if __name__ == "__main__":
    main()
