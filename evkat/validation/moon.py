"""The night sky with the Moon against a real zenith photometer: the Cork SQM nights of 2019.

    PYTHONPATH=. python -m evkat.validation.moon [--data DIR] [--figure docs/validation/moon_cork.png]

(``python -m evkat.validation`` runs it with the rest: its table in docs/validation/tables.md,
its figures in results.json, the figure docs/validation/moon_cork.png.)

Data: ``../shared/data/sqm/cork-2019/`` (README there): 42 nights, 2019-04-19 … 05-31, a
zenith reading every 5 minutes from an SQM-LU-DL at Cloughleafin, Co. Cork (52.2533° N,
8.3605° W, 80 m). Compared, reading by reading, with the zenith brightness of:

- ``sun only``: the paper's model as Evkat reports it today (Sun plus the paper's constant
  floor, :func:`evkat.sky.paper.zenith_luminance`);
- ``Evkat (paper Moon)``: :func:`evkat.night.prediction.zenith_prediction` (the sky's
  components by :func:`evkat.sky.glow.night_sky`) with the Moon by the paper's model;
- ``K&S 1991``: the same with the Moon by Krisciunas & Schaefer 1991;
- ``measured mode``: the same in the measured-sky mode (:mod:`evkat.sky.measured`), held out
  night by night; added by :func:`evkat.validation.measured.cork_whole_night`, which fits it.

The two night-sky models are run twice: with the natural floor alone (nothing known about the
site), and with the site's artificial light given as an SQM value *held out night by night*:
for each night, the median of the clear moonless dark readings of all the *other* nights (the
only number taken from the data; nothing else is fitted).

Clear spells are found from the data alone, without a model
(:func:`evkat.devices.sqm.clear.clear_mask`, shared with ``evkat sqm compare``): a reading
is clear when a quadratic through the 9 readings centred on it (45 minutes, no gap over 6
minutes) leaves an RMS residual under 0.03 mag/arcsec², and clear spells are runs of at least
6 such readings (30 minutes). Passing clouds make the SQM jump by tenths of a magnitude from
one reading to the next; a clear sky changes smoothly, even through twilight. Limit: a uniform
overcast is smooth too; at this semi-rural site it shows as a moonless dark sky much brighter
than the clear nights, which the "moonless" class reveals in its spread.

Classes (Sun and Moon elevations geometric, at the reading's time): twilight (Sun −18°…−6°,
Moon below −2°), moonless night (Sun below −18°, Moon below −2°), moonlit night (Sun below −18°,
Moon above +5°; split by the Moon's elevation and illuminated fraction).

The files are read by Evkat's one SQM log reader (:func:`evkat.devices.sqm.logs.read_log`);
the predictions are :func:`evkat.night.prediction.zenith_prediction`'s, the function every
zenith brightness in Evkat comes from.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import glob
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evkat.devices.sqm.clear import clear_mask  # noqa: F401 - the criterion, one home
from evkat.night.prediction import zenith_prediction
from evkat.sky import paper, photometry

REPO = Path(__file__).resolve().parents[2]
DATA = REPO.parent / "shared" / "data" / "sqm" / "cork-2019"
#: The logger's place (README, and each file's header).
SITE = dict(latitude=52.2533, longitude=-8.3605, height_m=80.0)


# ---------------------------------------------------------------------------------------------
# The readings, by Evkat's one SQM log reader (evkat.devices.sqm.logs.read_log)


def read_dat(path):
    """(UTC POSIX seconds, MSAS) of one SQM log, read by :func:`evkat.devices.sqm.logs.read_log`
    (the IDA format's rows; rows the reader cannot use are set aside, not guessed)."""
    from evkat.devices.sqm.logs import read_log

    log = read_log(path, errors="report")
    seconds = log.utc.astype("datetime64[ns]").astype("int64") / 1e9
    return seconds, np.asarray(log.msas, dtype=float)


def load(folder=DATA):
    """All readings of the folder's ``.dat`` files, one per time, in time order."""
    files = sorted(glob.glob(str(Path(folder) / "*.dat")))
    if not files:
        raise FileNotFoundError(f"no SQM .dat files in {folder}")
    seconds, msas = zip(*(read_dat(f) for f in files))
    seconds, msas = np.concatenate(seconds), np.concatenate(msas)
    seconds, keep = np.unique(seconds, return_index=True)
    return seconds, msas[keep]


# ---------------------------------------------------------------------------------------------
# Clear spells and nights, from the data


def nights_of(seconds, gap_s=3 * 3600):
    """Night number of each reading: readings more than ``gap_s`` apart start a new night."""
    return np.concatenate([[0], np.cumsum(np.diff(seconds) > gap_s)])


# ---------------------------------------------------------------------------------------------
# The comparison


@dataclass
class Readings:
    seconds: np.ndarray
    measured: np.ndarray
    night: np.ndarray
    clear: np.ndarray
    sun_elevation: np.ndarray
    moon_elevation: np.ndarray
    moon_fraction: np.ndarray
    models: dict  # name → predicted mag/arcsec²
    held_out_sqm: np.ndarray | None = None  # per reading: the other nights' clear dark median


def _site_sqm_held_out(r, dark_moonless):
    """Per reading: the median clear moonless dark reading of all the other nights."""
    out = np.full(r.seconds.shape, np.nan)
    for k in np.unique(r.night):
        others = dark_moonless & (r.night != k)
        if np.any(others):
            out[r.night == k] = np.median(r.measured[others])
    return out


def compute(folder=DATA):
    """The readings with every model's prediction (:class:`Readings`)."""
    seconds, measured = load(folder)
    times = (seconds * 1e9).astype("int64").astype("datetime64[ns]")  # UTC
    place = (SITE["latitude"], SITE["longitude"], SITE["height_m"])
    # The paper's defaults (T = 3, 300 DU) at the site's height, for every model alike.
    # The paper mode named: the predictions' default is the measured mode (its columns are
    # evkat.validation.measured's, held out).
    air = dict(turbidity=3.0, ozone_du=300.0, model="paper")
    base = zenith_prediction(times, *place, **air)
    night = nights_of(seconds)
    r = Readings(seconds, measured, night, clear_mask(seconds, measured), base.sun_elevation,
                 base.moon_elevation, base.moon_illuminated, {})
    h_km = SITE["height_m"] / 1000.0
    r.models["sun only (today)"] = photometry.luminance_to_mag(
        paper.zenith_luminance(90.0 - base.sun_elevation, altitude_km=h_km))
    dark_moonless = r.clear & (r.sun_elevation < -18.0) & (r.moon_elevation < -2.0)
    held_out = r.held_out_sqm = _site_sqm_held_out(r, dark_moonless)
    for label, model in (("Evkat (paper Moon)", "paper"), ("K&S 1991", "ks")):
        r.models[label] = (base if model == "paper" else
                           zenith_prediction(times, *place, moon_model=model, **air)).mag
        with_site = np.full(measured.shape, np.nan)
        for sqm in np.unique(held_out[np.isfinite(held_out)]):
            sel = held_out == sqm
            with_site[sel] = zenith_prediction(times[sel], *place, moon_model=model,
                                               sqm=min(sqm, 22.5), **air).mag
        r.models[label + " + site SQM (held out)"] = with_site
    return r


def classes(r):
    """Name → boolean mask over the clear readings."""
    s, mo, k = r.sun_elevation, r.moon_elevation, r.moon_fraction
    night = r.clear & (s < -18.0)
    moonlit = night & (mo > 5.0)
    out = {
        "twilight (Sun −18°…−6°, Moon down)": r.clear & (s > -18.0) & (s < -6.0) & (mo < -2.0),
        "twilight, Sun −12°…−6°": r.clear & (s >= -12.0) & (s < -6.0) & (mo < -2.0),
        "twilight, Sun −18°…−12°": r.clear & (s > -18.0) & (s < -12.0) & (mo < -2.0),
        "moonless night": night & (mo < -2.0),
        "moonlit night, all": moonlit,
        "moonlit, Moon 5°–20° up": moonlit & (mo < 20.0),
        "moonlit, Moon 20°–40° up": moonlit & (mo >= 20.0) & (mo < 40.0),
        "moonlit, Moon > 40° up": moonlit & (mo >= 40.0),
        "moonlit, lit < 50 %": moonlit & (k < 0.5),
        "moonlit, lit 50–90 %": moonlit & (k >= 0.5) & (k < 0.9),
        "moonlit, lit > 90 %": moonlit & (k >= 0.9),
    }
    return out


def summary(r):
    """Per class and model: readings, nights, median and RMS of model − measured (mag)."""
    rows = []
    for name, sel in classes(r).items():
        row = {"class": name, "readings": int(sel.sum()), "nights": int(np.unique(r.night[sel]).size)}
        for label, pred in r.models.items():
            d = (pred - r.measured)[sel]
            d = d[np.isfinite(d)]
            row[label] = (float(np.median(d)), float(np.sqrt(np.mean(d ** 2)))) if d.size else None
        rows.append(row)
    return rows


def headline(r) -> dict:
    """The JSON form of :func:`summary` (results.json): class → readings, nights, and per
    model {"median", "rms"} of model − measured, mag/arcsec² (None: no reading)."""
    out = {}
    for row in summary(r):
        out[row["class"]] = {"readings": row["readings"], "nights": row["nights"], **{
            label: (None if row[label] is None else
                    {"median": round(row[label][0], 3), "rms": round(row[label][1], 3)})
            for label in r.models}}
    sqm = r.held_out_sqm[np.isfinite(r.held_out_sqm)]
    out["clear_readings"] = {"clear": int(r.clear.sum()), "all": int(r.clear.size),
                             "held_out_sqm_min": round(float(sqm.min()), 3),
                             "held_out_sqm_max": round(float(sqm.max()), 3)}
    return out


def markdown(r):
    """The docs/validation.md section's table (model − measured: median / RMS, mag/arcsec²)."""
    rows = summary(r)
    labels = list(r.models)
    lines = ["| class | readings (nights) | " + " | ".join(labels) + " |",
             "|---|---|" + "---|" * len(labels)]
    for row in rows:
        cells = [f"{v[0]:+.2f} / {v[1]:.2f}" if v else "—" for v in (row[k] for k in labels)]
        lines.append(f"| {row['class']} | {row['readings']} ({row['nights']}) | "
                     + " | ".join(cells) + " |")
    sqm = r.held_out_sqm[np.isfinite(r.held_out_sqm)]
    lines += ["", f"Clear readings: {int(r.clear.sum())} of {r.clear.size} "
              f"({100 * r.clear.mean():.0f} %), {np.unique(r.night[r.clear]).size} of "
              f"{np.unique(r.night).size} nights. Held-out site SQM: {sqm.min():.2f}…{sqm.max():.2f} "
              "mag/arcsec² (median clear moonless dark reading of the other nights)."]
    return "\n".join(lines)


#: Nights drawn in the figure (evening dates): the near-full Moon, a first-quarter Moon, the
#: new Moon.
FIGURE_NIGHTS = ("2019-04-19", "2019-05-13", "2019-05-04")


def figure(r, path):
    """Measured and modelled zenith brightness over three nights (matplotlib, Agg) → ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FIGURE_NIGHTS), figsize=(15, 5.0), sharey=True)
    styles = {"sun only (today)": ("C3", ":"), "Evkat (paper Moon) + site SQM (held out)": ("C0", "-"),
              "K&S 1991 + site SQM (held out)": ("C1", "--"),
              "measured mode + site SQM (held out)": ("C2", "-.")}
    for ax, day in zip(axes, FIGURE_NIGHTS):
        start = _dt.datetime.fromisoformat(day + "T12:00+00:00").timestamp()
        sel = (r.seconds >= start) & (r.seconds < start + 86400.0)
        hours = (r.seconds[sel] - start) / 3600.0 + 12.0
        ax.plot(hours, r.measured[sel], ".", color="0.6", ms=4, label="SQM, all readings")
        clear = sel & r.clear
        ax.plot((r.seconds[clear] - start) / 3600.0 + 12.0, r.measured[clear], "k.", ms=5,
                label="SQM, clear spells")
        for label, (colour, ls) in styles.items():
            if label not in r.models:  # the measured mode's: evkat.validation.measured adds it
                continue
            ax.plot(hours, r.models[label][sel], color=colour, ls=ls, lw=1.4, label=label)
        up = r.moon_elevation[sel] > 0.0
        frac = float(np.median(r.moon_fraction[sel]))
        ax.fill_between(hours, 8, 23, where=up, color="C8", alpha=0.12, lw=0,
                        label="Moon above the horizon")
        ax.set_title(f"night of {day}, Moon {100 * frac:.0f} % lit")
        ax.set_xlabel("hours UTC (24 = midnight)")
        ax.set_xlim(hours.min(), hours.max())
        ax.grid(alpha=0.3)
    axes[0].set_ylim(22.5, 9.0)
    axes[0].set_ylabel("zenith brightness, mag/arcsec²")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.suptitle("Cork 2019, SQM-LU-DL at the zenith: measured and modelled")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--figure", help="also draw the three-night figure to this PNG")
    args = ap.parse_args(argv)
    r = compute(args.data)
    print(markdown(r))
    if args.figure:
        figure(r, args.figure)


if __name__ == "__main__":
    main()
