"""All the validation's numbers in one place: :func:`compute` (used by the figures, the tables
of docs/validation/ and the tests)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from evkat.validation import comparison, kider, photometry

ABSOLUTE = [name for name, (_, absolute) in comparison.MODELS.items() if absolute]


@dataclass
class Results:
    data_csv: Path
    astm_path: Path
    geometries: list
    best_turbidity: dict  # model name → best single T (absolute models)
    turbidity_curves: dict  # model name → median RMS over TURBIDITY_GRID
    at_default: dict  # model name → ModelResult at T = 3 (CIE: shape only)
    at_best: dict  # model name → ModelResult at its best T
    colour: list  # per scan: dict of per-direction arrays (comparison.chromaticity_errors)
    table_1: tuple = field(default=())
    lbl_band: tuple = field(default=())
    patat: dict = field(default_factory=dict)  # "sea level" / "Paranal 2.635 km" → patat_comparison

    def headline(self) -> dict:
        """The numbers docs/validation.md quotes and tests pin (plain floats)."""
        h = {}
        for name, r in self.at_default.items():
            h[f"{name} @T=3"] = r.summary()
        for name, r in self.at_best.items():
            h[f"{name} @best T"] = r.summary()
        h["colour"] = self.colour_summary()
        ts, pub, model, diff = self.table_1
        h["table_1"] = {f"{t:g}": {"published": float(p), "evkat": round(float(m), 3)}
                        for t, p, m in zip(ts, pub, model)}
        h["patat"] = {site: patat_summary(*c) for site, c in self.patat.items()}
        z = comparison.lbl_zenith_ratio(self.geometries)
        h["LBL @T=3"] = {"zenith_ratio_median": float(np.median(z)), "zenith_ratio_min": float(z.min()),
                         "zenith_ratio_max": float(z.max())}
        lo, hi, at_lo, at_hi = self.lbl_band
        h["lbl_band_percent"] = {"min": lo, "max": hi, "elevation_at_min": at_lo,
                                 "elevation_at_max": at_hi}
        return h

    def colour_summary(self) -> dict:
        """Medians over all scans of the per-direction colour differences (sample 0 left out)."""
        keep = np.arange(81) != kider.BAD_SAMPLE
        low = np.isclose(self.geometries[0].scan.elevation, 12.1151)
        cat = lambda key: np.concatenate([c[key][keep] for c in self.colour])  # noqa: E731
        cat_low = lambda key: np.concatenate([c[key][keep & low] for c in self.colour])  # noqa: E731
        x, y = cat("x"), cat("y")
        out = {}
        for label in ("srgb", "spectral", "floor", "preetham"):
            dx, dy = cat(f"{label}_x") - x, cat(f"{label}_y") - y
            lx, ly = cat_low(f"{label}_x") - cat_low("x"), cat_low(f"{label}_y") - cat_low("y")
            out[label] = {"median_dxy": float(np.median(np.hypot(dx, dy))),
                          "median_dx": float(np.median(dx)), "median_dy": float(np.median(dy)),
                          "horizon_ring_median_dxy": float(np.median(np.hypot(lx, ly))),
                          "p90_dxy": float(np.percentile(np.hypot(dx, dy), 90))}
        for ratio in ("BG", "RG"):
            model = cat(f"model_{ratio}")
            out[f"{ratio}_model_over_measured"] = float(np.median(model / cat(f"meas_{ratio}")))
            out[f"{ratio}_model_over_measured_raw"] = float(np.median(model / cat(f"meas_{ratio}_raw")))
        return out


def patat_summary(ts, published, model, diff) -> dict:
    """Evkat − Patat (mag/arcsec²) over 95°–105°: extremes, mean, RMS and whole-degree values."""
    whole = np.isclose(ts, np.round(ts))
    return {"min": float(diff.min()), "zenith_at_min": round(float(ts[np.argmin(diff)]), 2),
            "max": float(diff.max()), "zenith_at_max": round(float(ts[np.argmax(diff)]), 2),
            "max_abs": float(np.abs(diff).max()), "mean": float(diff.mean()),
            "rms": float(np.sqrt(np.mean(diff ** 2))),
            "by_degree": {f"{t:.0f}": {"patat": round(float(p), 3), "evkat": round(float(m), 3),
                                       "difference": round(float(d), 3)}
                          for t, p, m, d in zip(ts[whole], published[whole], model[whole], diff[whole])}}


def patat_comparisons() -> dict:
    """Evkat against the Patat et al. 2006 fit at the paper's defaults, at sea level and at Paranal."""
    return {"sea level": photometry.patat_comparison(),
            f"Paranal {photometry.PARANAL_ALTITUDE_KM:g} km":
                photometry.patat_comparison(altitude_km=photometry.PARANAL_ALTITUDE_KM)}


def compute(data=None) -> Results:
    """Run every comparison on the Kider data found from ``data`` (see :func:`kider.find_csv`)."""
    csv = kider.find_csv(data)
    astm = csv.parent.parent / "bruneton-inputs" / "astm-g173.txt"
    geometries = [comparison.geometry(s) for s in kider.load_scans(csv)]
    curves, best, at_default, at_best = {}, {}, {}, {}
    for name in comparison.MODELS:
        at_default[name] = comparison.evaluate(name, geometries, comparison.DEFAULT_TURBIDITY)
    for name in ABSOLUTE:
        curves[name] = comparison.turbidity_scan(name, geometries)
        best[name] = float(comparison.TURBIDITY_GRID[np.argmin(curves[name])])
        at_best[name] = comparison.evaluate(name, geometries, best[name])
    colour = [comparison.chromaticity_errors(g, astm) for g in geometries]
    return Results(csv, astm, geometries, best, curves, at_default, at_best, colour,
                   table_1=photometry.table_1_comparison(), lbl_band=photometry.lbl_band(), patat=patat_comparisons())
