"""The validation's figures (matplotlib, Agg), each from :class:`report.Results`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evkat import sky
from evkat.validation import comparison, kider, peers, photometry

#: Scans shown in the per-direction maps: mid-morning, near noon, low Sun (September).
MAP_SCANS = ("2013-05-27 09:30", "2013-05-27 12:00", "2013-09-24 07:50")
MAP_MODELS = ("Evkat", "Preetham 1999", "CIE type 12")
COLOURS = {"Evkat": "C0", "Evkat at 250 m": "C9", "Preetham 1999": "C1", "CIE type 12": "C2", "LBL": "C3", "measured": "k"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _polar_scatter(ax, g, values, norm, cmap):
    """The 81 directions as a fisheye (Sun-relative azimuth up, radius = view zenith)."""
    theta = np.radians(g.delta_azimuth)
    sc = ax.scatter(theta[g.mask], g.view_zenith[g.mask], c=values[g.mask], cmap=cmap, norm=norm,
                    s=55, edgecolors="k", linewidths=0.3)
    out = ~g.mask
    ax.scatter(theta[out], g.view_zenith[out], marker="x", color="0.45", s=22, linewidths=0.8)
    ax.plot([0.0], [g.sun_zenith.mean()], marker="*", color="gold", markersize=14,
            markeredgecolor="k")
    ax.set_theta_zero_location("N")
    ax.set_rlim(0, 90)
    ax.set_rticks([30, 60, 90])
    ax.set_yticklabels([])
    ax.set_xticklabels([])
    return sc


def error_maps(results, path: Path):
    """Relative error of L/Lz per direction, three scans × three models, at T = 3."""
    plt = _plt()
    from matplotlib.colors import TwoSlopeNorm

    by_label = {g.scan.label: g for g in results.geometries}
    names = list(MAP_MODELS)
    fig, axes = plt.subplots(len(MAP_SCANS), len(names), figsize=(9.5, 10),
                             subplot_kw={"projection": "polar"}, layout="constrained")
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-50.0, vmax=50.0)
    for i, label in enumerate(MAP_SCANS):
        g = by_label[label]
        for j, name in enumerate(names):
            fn, _ = comparison.MODELS[name]
            err = 100.0 * comparison.relative_errors(fn(g, comparison.DEFAULT_TURBIDITY), g)
            rms = 100.0 * comparison.distribution_rms(fn(g, comparison.DEFAULT_TURBIDITY), g)
            sc = _polar_scatter(axes[i, j], g, np.clip(err, -50, 50), norm, "RdBu_r")
            axes[i, j].set_title(f"{name}: RMS {rms:.0f} %" if i else f"{name}\nRMS {rms:.0f} %",
                                 fontsize=9)
        axes[i, 0].text(-0.25, 0.5, f"{label}\nθs {g.sun_zenith.mean():.0f}°", rotation=90,
                        transform=axes[i, 0].transAxes, ha="center", va="center", fontsize=9)
    fig.colorbar(sc, ax=axes, shrink=0.5, label="(L/Lz) model / measured − 1, % (clipped ±50)")
    fig.suptitle("Sky luminance distribution vs Kider 2014 scans (T = 3; Sun ★ up, radius = view zenith;\n"
                 "red: model too bright, blue: too dark; ×: left out — sample 0, zenith, < 15° from the Sun)",
                 fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def chromaticity_maps(results, path: Path):
    """Per-direction chromaticity error of Evkat (both readings) and Preetham, one scan each row."""
    plt = _plt()
    from matplotlib.colors import Normalize

    by_label = {g.scan.label: g for g in results.geometries}
    colour = {g.scan.label: c for g, c in zip(results.geometries, results.colour)}
    readings = [("srgb", "Evkat as linear sRGB"), ("spectral", "Evkat as spectral samples"),
                ("preetham", "Preetham 1999")]
    fig, axes = plt.subplots(len(MAP_SCANS), 3, figsize=(9.5, 10), subplot_kw={"projection": "polar"},
                             layout="constrained")
    norm = Normalize(vmin=0.0, vmax=0.06)
    for i, label in enumerate(MAP_SCANS):
        g, c = by_label[label], colour[label]
        keep = np.arange(81) != kider.BAD_SAMPLE
        g_all = type(g)(**{**g.__dict__, "mask": keep})
        for j, (key, title) in enumerate(readings):
            d = np.hypot(c[f"{key}_x"] - c["x"], c[f"{key}_y"] - c["y"])
            sc = _polar_scatter(axes[i, j], g_all, d, norm, "viridis")
            axes[i, j].set_title(f"{title}\nmedian {np.median(d[keep]):.3f}", fontsize=9)
        axes[i, 0].text(-0.25, 0.5, f"{label}\nθs {g.sun_zenith.mean():.0f}°", rotation=90,
                        transform=axes[i, 0].transAxes, ha="center", va="center", fontsize=9)
    fig.colorbar(sc, ax=axes, shrink=0.5, label="|Δ(x, y)| model − measured (CIE 1931)")
    fig.suptitle("Chromaticity error per direction (T = 3; Sun ★ up; sample 0 left out)", fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _minutes(t):
    h, m = t.split(":")
    return int(h) + int(m) / 60.0


def _gapped(t, v):
    """Insert NaN where consecutive times are over an hour apart, so lines do not bridge them."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    cut = np.flatnonzero(np.diff(t) > 1.0) + 1
    return np.insert(t, cut, np.nan), np.insert(v, cut, np.nan)


def zenith_over_day(results, path: Path):
    """Measured zenith luminance of every scan against Evkat, Preetham and LBL, by local time."""
    plt = _plt()
    dates = sorted({g.scan.date for g in results.geometries})
    fig, axes = plt.subplots(1, len(dates), figsize=(11, 4.4), sharey=True)
    best = results.best_turbidity
    for ax, date in zip(axes, dates):
        gs = [g for g in results.geometries if g.scan.date == date]
        t = np.array([_minutes(g.scan.time_local) for g in gs]) + kider.SCAN_SECONDS / 3600.0
        tz = np.array([g.sun_zenith[kider.ZENITH_SAMPLE] for g in gs])
        curves = [
            (sky.zenith_luminance(tz, turbidity=3.0), "-s", "C0", "Evkat T = 3", "C0"),
            (sky.zenith_luminance(tz, turbidity=best["Evkat"]), "--s", "C0",
             f"Evkat T = {best['Evkat']:g} (best distribution)", "none"),
            (peers.lbl_zenith_luminance(tz, 3.0), "-^", "C3", "LBL T = 3", "C3"),
            (peers.preetham_zenith_luminance(tz, 3.0), "-v", "C1", "Preetham T = 3", "C1"),
        ]
        for v, style, colour, label, mfc in curves:
            ax.plot(*_gapped(t, v), style, color=colour, mfc=mfc, label=label)
        ax.plot(t, [g.scan.luminance[kider.ZENITH_SAMPLE] for g in gs], "ko", label="measured (Kider 2014)")
        ax.set_yscale("log")
        ax.set_title(f"{date} (Cornell)")
        ax.set_xlabel("local time EDT, h (zenith sample, end of scan)")
        ax.grid(True, which="both", alpha=0.3)
        last = -np.inf
        for ti, z in zip(t, tz):
            if ti - last > 0.3:
                ax.annotate(f"{z:.0f}°", (ti, 300), fontsize=7, ha="center", color="0.4")
                last = ti
    axes[0].set_ylabel("zenith luminance, cd/m² (grey: Sun zenith angle)")
    axes[1].legend(fontsize=8, loc="center left")
    axes[0].set_ylim(250, 20000)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def turbidity_curves(results, path: Path):
    """Median distribution RMS over the scans against the turbidity."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    T = comparison.TURBIDITY_GRID
    for name, curve in results.turbidity_curves.items():
        ax.plot(T, 100 * curve, color=COLOURS[name], label=f"{name} (best T = {results.best_turbidity[name]:g})")
    cie = 100 * np.median(results.at_default["CIE type 12"].rms)
    ax.axhline(cie, color=COLOURS["CIE type 12"], ls="--", label="CIE type 12 (no turbidity)")
    ax.axvline(3.0, color="0.5", ls=":", label="paper default T = 3")
    ax.set_xlabel("turbidity T")
    ax.set_ylabel("median RMS error of L/Lz over 20 scans, %")
    ax.set_ylim(0, 60)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def twilight(results, path: Path):
    """Evkat's zenith brightness through twilight against the paper's Table 1."""
    plt = _plt()
    ts = np.arange(85.0, 108.01, 0.1)
    m = photometry.zenith_mag(ts)
    t1, pub, model, diff = results.table_1
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(ts, m, color="C0", label="Evkat (T = 3, 300 DU, sea level)")
    ax.plot(t1, pub, "ko", label="paper Table 1 (averaged measurements)")
    ax.invert_yaxis()
    ax.set_ylabel("zenith brightness, mag/arcsec²")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax2.bar(t1, diff, width=0.8, color="C0")
    ax2.axhspan(-1, 1, color="0.9", zorder=0)
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylim(-1.2, 1.2)
    ax2.set_ylabel("Evkat − Table 1, mag")
    ax2.set_xlabel("Sun zenith angle θs, degrees")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


#: Paranal's dark-sky zenith brightness in V, mag/arcsec² (Patat 2003), for orientation only.
PARANAL_NIGHT_V = 21.6


def twilight_paranal(results, path: Path):
    """Evkat's zenith brightness against the Patat et al. 2006 Paranal V-band fit, 95°–105°."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.4]})
    ts, patat = next(iter(results.patat.values()))[:2]
    ax.fill_between(ts, patat - photometry.PATAT_RMS, patat + photometry.PATAT_RMS, color="0.85",
                    label=f"Patat et al. 2006 fit ± its RMS scatter {photometry.PATAT_RMS:g} mag")
    ax.plot(ts, patat, "k-", label="Patat et al. 2006 fit (Paranal, V)")
    ax.axhline(PARANAL_NIGHT_V, color="0.4", ls=":", lw=1,
               label=f"Paranal dark night sky, V ≈ {PARANAL_NIGHT_V:g} (Patat 2003)")
    for (site, (_, _, model, diff)), colour in zip(results.patat.items(), ("C0", "C9")):
        label = f"Evkat, T = 3, 300 DU, {site}"
        ax.plot(ts, model, color=colour, label=label)
        ax2.plot(ts, diff, color=colour, label=site)
    ax.invert_yaxis()
    ax.set_ylabel("zenith brightness, mag/arcsec²")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax2.axhspan(-photometry.PATAT_RMS, photometry.PATAT_RMS, color="0.9", zorder=0)
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylim(-1.4, 1.4)
    ax2.set_ylabel("Evkat − Patat, mag\n(+: Evkat darker)")
    ax2.set_xlabel("Sun zenith distance ζ, degrees")
    ax2.set_xlim(*photometry.PATAT_ZENITH)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def daylight_zenith(results, path: Path):
    """Evkat against the LBL and Preetham zenith formulas at T = 3, 2°–75° elevation."""
    plt = _plt()
    e, ev, lbl, pr = photometry.lbl_comparison()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 2]})
    ax.plot(e, ev / 1000, color=COLOURS["Evkat"], label="Evkat")
    ax.plot(e, lbl / 1000, color=COLOURS["LBL"], label="LBL (Karayel et al. 1984)")
    ax.plot(e, pr / 1000, color=COLOURS["Preetham 1999"], label="Preetham 1999")
    ax.set_ylabel("zenith luminance, kcd/m² (T = 3)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    lo, hi = photometry.PAPER_LBL_BAND
    ax2.axhspan(lo, hi, color="0.88", label=f"paper's claim ({hi:+.0f}/{lo:+.0f} %)")
    ax2.plot(e, 100 * (ev / lbl - 1), color=COLOURS["Evkat"], label="Evkat / LBL − 1")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_ylabel("difference from LBL, %")
    ax2.set_xlabel("solar elevation, degrees")
    ax2.set_ylim(-40, 40)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def spectral_ratios(results, path: Path):
    """Evkat's B/G and R/G against the measured spectral ratios, every direction of every scan."""
    plt = _plt()
    keep = np.arange(81) != kider.BAD_SAMPLE
    cat = lambda k: np.concatenate([c[k][keep] for c in results.colour])  # noqa: E731
    elev = np.concatenate([g.scan.elevation[keep] for g in results.geometries])
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.6), layout="constrained")
    for ax, key, title in ((axes[0], "BG", "B/G: model 440/550 nm, measured 450/550 nm"),
                           (axes[1], "RG", "R/G: 680/550 nm (measured 680 from 650, 700)")):
        meas, model = cat(f"meas_{key}"), cat(f"model_{key}")
        sc = ax.scatter(meas, model, c=elev, cmap="viridis", s=8)
        lim = [min(meas.min(), model.min()) * 0.95, max(meas.max(), model.max()) * 1.05]
        ax.plot(lim, lim, "k-", lw=0.7, label="equal")
        ax.set_xlim(lim)
        ax.set_ylim(lim)
        ax.set_xlabel("measured ratio ÷ solar ratio (ASTM G-173 extraterrestrial)")
        ax.set_ylabel("Evkat channel ratio (T = 3)")
        ax.set_title(f"{title}\nmedian model/measured {np.median(model / meas):.2f}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.colorbar(sc, ax=axes, label="view elevation, degrees")
    fig.savefig(path, dpi=90)
    plt.close(fig)


ALL = {
    "error_maps.png": error_maps,
    "chromaticity_maps.png": chromaticity_maps,
    "zenith_over_day.png": zenith_over_day,
    "turbidity.png": turbidity_curves,
    "twilight.png": twilight,
    "twilight_paranal.png": twilight_paranal,
    "daylight_zenith.png": daylight_zenith,
    "spectral_ratios.png": spectral_ratios,
}


def draw_all(results, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fn in ALL.items():
        fn(results, out_dir / name)
        paths.append(out_dir / name)
    return paths
