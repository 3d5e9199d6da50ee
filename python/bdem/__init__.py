"""bdem from Python: bonded discrete-element runs of uniaxial compression.

The engine is bdem's Rust library (the extension module ``bdem._bdem``): the same decks,
keys, units and validation as the command line, and the same results to the byte.

    >>> import bdem
    >>> deck = bdem.Deck.preset("small").set("contact.mu", 0.3)
    >>> run = bdem.run(deck, out="out/small")          # doctest: +SKIP
    >>> run.summary["sigma_c_pa"], run.curve["eps_yy"].shape   # doctest: +SKIP

Units are SI throughout (m, s, Pa, N/m), as in the deck keys' names; strains are
dimensionless, compression positive. Errors are exceptions: :class:`DeckError` (a
``ValueError``) for a refused deck, naming the key, the value and what is allowed;
:class:`InstabilityError` when the watchdog stops a run; :class:`BackendError` when the
backend asked for cannot run; :class:`RunFailed` for anything else.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
from pathlib import Path
from typing import Any, Dict, Optional, Union

import numpy as np

from ._bdem import BackendError, Deck, DeckError, InstabilityError, RunFailed, __version__
from ._bdem import presets as _presets
from ._bdem import run as _run

__all__ = [
    "BackendError",
    "Deck",
    "DeckError",
    "InstabilityError",
    "Run",
    "RunFailed",
    "__version__",
    "presets",
    "read_table",
    "run",
    "study_results",
]


def presets() -> Dict[str, str]:
    """The embedded presets, name -> description (``paper``: the paper's 4000 particles;
    ``small``: 300 particles for laptops and tests)."""
    return dict(_presets())


def read_table(text: str) -> Dict[str, np.ndarray]:
    """A table bdem writes (CSV with a header) as a dict of numpy arrays, one per column in
    file order: ``int64`` for columns of integers (steps, counts, particle ids), ``float64``
    for reals (bdem writes them in shortest round-trip form, so the arrays hold the exact
    values computed; an empty field is NaN), and ``str`` (numpy ``<U``) otherwise (a
    break's mode)."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    columns: Dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        values = [r[k] for r in body]
        columns[name] = _column(values)
    return columns


def _column(values: list) -> np.ndarray:
    def is_int(v: str) -> bool:
        return v.lstrip("-").isdigit()

    if values and all(is_int(v) for v in values):
        return np.array([int(v) for v in values], dtype=np.int64)
    if values and all(v in ("true", "false") for v in values):
        return np.array([v == "true" for v in values], dtype=bool)
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=str)


class Run:
    """The result of :func:`run`.

    Attributes:
        curve: ``stress_strain.csv`` as numpy arrays, one per column: ``eps_yy`` (-),
            ``sigma_yy_contacts_pa``, ``sigma_yy_wall_pa``, ``sigma_xx_contacts_pa``,
            ``sigma_xy_contacts_pa`` (Pa), ``bonds_intact``, ``broken_tension``,
            ``broken_shear`` (counts, int64), ``kinetic_energy_j`` (J), ``step`` (int64),
            ``time_s`` (s), ``sigma_yy_bottom_wall_pa`` (Pa); float64 unless said.
        breaks: ``breaks.csv`` as numpy arrays: ``step``, ``time_s``, ``eps_yy``, ``i``,
            ``j``, ``mode`` (``tension`` or ``shear``), ``x_m``, ``y_m``.
        summary: ``summary.json`` as a dict (``sigma_c_pa``, ``youngs_modulus_pa``,
            ``eps_at_peak``, the time step and its bound, counts, the resolved deck, ...).
        out: the run folder when one was written, else None.
        texts: the three files' exact text, as ``bdem run`` writes them.
    """

    def __init__(self, curve_csv: str, breaks_csv: str, summary_json: str, out: Optional[Path]):
        self.texts = {"stress_strain.csv": curve_csv, "breaks.csv": breaks_csv, "summary.json": summary_json}
        self.curve = read_table(curve_csv)
        self.breaks = read_table(breaks_csv)
        self.summary = json.loads(summary_json)
        self.out = out

    def curve_frame(self):
        """The curve as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.curve)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"<bdem.Run sigma_c = {s['sigma_c_pa'] / 1e6:.4f} MPa at eps = {s['eps_at_peak']:.4f}, "
            f"{len(self.curve.get('eps_yy', []))} records, {len(self.breaks.get('step', []))} breaks"
            + (f", in {self.out}>" if self.out else ">")
        )


class _Progress:
    """The progress callback of :func:`run`: tqdm's bar per phase when tqdm is installed,
    else one line on stderr rewritten in place. ``close()`` ends the display."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm  # type: ignore
        except ImportError:
            tqdm = None
        self._tqdm = tqdm
        self._phase: Optional[str] = None
        self._bar: Any = None
        self._line = False

    def __call__(self, phase: str, done: int, total: int, message: str) -> None:
        if self._tqdm is not None:
            if self._phase != phase:
                if self._bar is not None:
                    self._bar.close()
                self._bar = self._tqdm(total=max(total, 1), desc=phase, unit="step", leave=False)
                self._phase = phase
            self._bar.total = max(total, done, 1)
            self._bar.n = done
            self._bar.set_postfix_str(message, refresh=True)
        else:
            pct = 100.0 * done / total if total else 0.0
            sys.stderr.write(f"\r{phase:>12} {pct:5.1f} % {message[:50]:<50}")
            sys.stderr.flush()
            self._line = True

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        if self._line:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run(
    deck: Union[Deck, str, os.PathLike],
    out: Optional[Union[str, os.PathLike]] = None,
    backend: str = "auto",
    threads: Optional[int] = None,
    progress: bool = True,
    allow_unstable_dt: bool = False,
) -> Run:
    """Runs the uniaxial compression test of ``deck`` (docs/model.md §7: deposition,
    settling, bonding, relaxation, compression) and returns its :class:`Run`.

    Args:
        deck: a :class:`Deck`, a preset's name (``"paper"``, ``"small"``) or a deck file.
        out: a run folder to write, the files of ``bdem run --out`` (``stress_strain.csv``,
            ``breaks.csv``, ``summary.json``, ``deck.toml``, ``stress_strain.png``);
            None writes nothing.
        backend: ``"auto"`` (CUDA when a device is usable, else the CPU), ``"cpu"`` or
            ``"cuda"``.
        threads: CPU threads (an integer >= 1; None: all cores). The result does not
            depend on it.
        progress: a progress bar (tqdm when installed, else a line on stderr); False is
            silent.
        allow_unstable_dt: run with a time step above its stability bound.

    Raises:
        DeckError: the deck is refused (the time step above its bound, without
            ``allow_unstable_dt``).
        InstabilityError: the watchdog stopped the run (with ``out``, the curve up to the
            last good record is written there).
        BackendError: ``backend="cuda"`` without a usable device, or an unknown backend.
        KeyboardInterrupt: Ctrl-C; the run stops at its next record and writes nothing.
    """
    if not isinstance(deck, Deck):
        name = os.fspath(deck)
        deck = Deck.preset(name) if name in presets() else Deck.from_toml(name)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads = {threads!r}: allowed an integer >= 1, or None for all cores")
    out_path = Path(out) if out is not None else None
    report = _Progress() if progress else None
    try:
        curve, breaks, summary = _run(deck, out_path, backend, threads, report, allow_unstable_dt)
    finally:
        if report is not None:
            report.close()
    return Run(curve, breaks, summary, out_path)


def study_results(out: Union[str, os.PathLike], frame: bool = False):
    """The table of a study folder's complete runs, ``OUT/results.csv`` (written by
    ``bdem study run`` / ``report`` / ``merge``), as a dict of numpy arrays, one per column
    (:func:`read_table`: ``run_id``, ``index``, one column per axis in the deck's units,
    ``sigma_c_pa``, ``youngs_modulus_pa`` (Pa; NaN where undefined), ``eps_at_peak``,
    counts, ``stop``, ``wall_imbalance_at_peak``, ...), or with ``frame=True`` a pandas
    DataFrame. ``FileNotFoundError`` when the folder has no table yet.
    """
    path = Path(out) / "results.csv"
    table = read_table(path.read_text())
    if frame:
        import pandas as pd

        return pd.DataFrame(table)
    return table
