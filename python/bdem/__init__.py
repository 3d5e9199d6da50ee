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
backend asked for cannot run; :class:`StudyError` (a ``ValueError``) for a refused study or
study option; :class:`ValidationError` when a validation cannot be made; :class:`RunFailed`
for anything else.

Studies (:func:`study`, :func:`study_status`, :func:`study_results`) and the cross-code
validation (:func:`validate`) go through the same library functions as ``bdem study run``,
``bdem study status`` and ``bdem validate``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._bdem import (
    BackendError,
    Deck,
    DeckError,
    InstabilityError,
    RunFailed,
    StudyError,
    ValidationError,
    __version__,
)
from ._bdem import presets as _presets
from ._bdem import run as _run
from ._bdem import study as _study
from ._bdem import study_status as _study_status
from ._bdem import validate as _validate

__all__ = [
    "BackendError",
    "Deck",
    "DeckError",
    "InstabilityError",
    "Run",
    "RunFailed",
    "StudyError",
    "ValidationError",
    "__version__",
    "presets",
    "read_table",
    "run",
    "study",
    "study_results",
    "study_status",
    "validate",
]


def __dir__() -> List[str]:
    """The package's names for ``dir(bdem)`` and completion: the public API (``__all__``)
    and the module's own dunders, not the modules and typing names it imports for its
    own use (``np``, ``os``, ``Dict``, ...; PEP 562)."""
    return sorted(set(__all__) | {k for k in globals() if k.startswith("__") and k.endswith("__")})


def _pandas():
    """pandas, for the ``frame`` forms; an ``ImportError`` that says how to install it
    when it is missing (it is an optional dependency: ``pip install pandas``)."""
    try:
        import pandas
    except ImportError as e:
        raise ImportError(
            "this needs pandas, an optional dependency of bdem: pip install pandas (or pip install 'bdem[pandas]')"
        ) from e
    return pandas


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
        diametral: the diametral test's results, ``summary["diametral"]`` (``peak_force_n``
            (N, per the 2D slice's thickness), ``line_load_n_per_mm``,
            ``tensile_strength_pa`` = 2F/(pi D t), ``displacement_at_peak_m``, breaks by mode,
            ``first_breaks`` with their distance from the loaded diameter); None for the
            uniaxial test.
        force_displacement: the diametral test's ``force_displacement.csv`` as numpy arrays
            (``displacement_m``, ``force_top_n``, ``force_bottom_n``, ``line_load_n_per_mm``,
            ``tensile_stress_pa``, ``broken_tension``, ``broken_shear``, ``step``,
            ``time_s``); None for the uniaxial test.
        out: the run folder when one was written, else None.
        texts: the run folder's data files' exact text (``stress_strain.csv``,
            ``breaks.csv``, ``deck.toml``, ``summary.json``, and the diametral test's
            ``force_displacement.csv``), as ``bdem run`` writes them.
    """

    def __init__(self, files: Dict[str, str], out: Optional[Path]):
        self.texts = dict(files)
        self.curve = read_table(files["stress_strain.csv"])
        self.breaks = read_table(files["breaks.csv"])
        self.summary = json.loads(files["summary.json"])
        self.diametral = self.summary.get("diametral")
        fd = files.get("force_displacement.csv")
        self.force_displacement = read_table(fd) if fd is not None else None
        self.out = out

    def curve_frame(self):
        """The curve as a pandas DataFrame (needs pandas: ``pip install pandas``; an
        ``ImportError`` saying so without it)."""
        return _pandas().DataFrame(self.curve)

    def __repr__(self) -> str:
        s = self.summary
        d = self.diametral
        if d is not None:
            return (
                f"<bdem.Run diametral: F_peak = {d['peak_force_n']:.4e} N ({d['line_load_n_per_mm']:.4f} N/mm), "
                f"sigma_t = {d['tensile_strength_pa'] / 1e6:.4f} MPa, "
                f"{len(self.curve.get('eps_yy', []))} records, {len(self.breaks.get('step', []))} breaks"
                + (f", in {self.out}>" if self.out else ">")
            )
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
        files = dict(_run(deck, out_path, backend, threads, report, allow_unstable_dt))
    finally:
        if report is not None:
            report.close()
    return Run(files, out_path)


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
        return _pandas().DataFrame(table)
    return table


def _option_value(value: Any) -> str:
    """The text of a value in an option ``KEY=VALUE`` (``--set``, ``--subset``): booleans as
    ``true``/``false``, numbers by ``repr`` (the shortest text that reads back to the same
    double), strings as given."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    raise StudyError(f"an option value is a number, true/false or a string, not {type(value).__name__}")


def _subsets(subset: Union[None, Mapping[str, Any], Sequence[str]]) -> List[str]:
    if subset is None:
        return []
    if isinstance(subset, Mapping):
        out = []
        for axis, values in subset.items():
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
                values = [values]
            out.append(f"{axis}=" + ",".join(_option_value(v) for v in values))
        return out
    if isinstance(subset, str):
        return [subset]
    return [str(x) for x in subset]


def _sets(overrides: Union[None, Mapping[str, Any], Sequence[str]]) -> List[str]:
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [f"{k}={_option_value(v)}" for k, v in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return [str(x) for x in overrides]


def _shard(shard: Union[None, str, Tuple[int, int]]) -> Optional[str]:
    if shard is None or isinstance(shard, str):
        return shard
    i, n = shard
    return f"{i}/{n}"


class _StudyProgress:
    """The progress display of :func:`study`: tqdm's bar over the session's runs when tqdm
    is installed (the lines that are not runs written above it), else the lines of ``bdem
    study run`` on stderr."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm  # type: ignore
        except ImportError:
            tqdm = None
        self._tqdm = tqdm
        self._bar: Any = None

    def __call__(self, event: str, text: str, ended: int, of: int) -> None:
        if self._tqdm is None:
            line = f"[{ended}/{of}] {text}" if event == "run" else text
            sys.stderr.write(line + "\n")
            sys.stderr.flush()
            return
        if event == "plan":
            self._tqdm.write(text, file=sys.stderr)
            self._bar = self._tqdm(total=max(of, 1), desc="study", unit="run", leave=False)
        elif event == "run" and self._bar is not None:
            self._bar.n = ended
            self._bar.set_postfix_str(text.split(":")[0], refresh=True)
        else:
            self._tqdm.write(text, file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def study(
    spec_or_name: Optional[Union[str, os.PathLike]] = None,
    out: Optional[Union[str, os.PathLike]] = None,
    *,
    realizations: Optional[int] = None,
    subset: Union[None, Mapping[str, Any], Sequence[str]] = None,
    particles: Optional[int] = None,
    set: Union[None, Mapping[str, Any], Sequence[str]] = None,
    backend: str = "auto",
    threads: Optional[int] = None,
    gpus: Optional[str] = None,
    shard: Union[None, str, Tuple[int, int]] = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> Dict[str, Any]:
    """Runs a parameter study into the folder ``out``, or resumes it there, as ``bdem study
    run`` does (the same library function, the same study folder and files: each run
    stored in ``out/runs/<id>/`` as soon as it finishes, then ``results.csv``, the figures
    and ``report.md``; not for a shard). Runs already complete are skipped, so calling it
    again after an interruption goes on where the study stopped.

    Args:
        spec_or_name: an embedded study (``"paper"``: docs/model.md §8, 400 runs of 4000
            particles) or a study file (TOML). None: the study already in ``out`` (a
            resume), else ``"paper"``.
        out: the study folder (default ``out/study/NAME``). If it holds a study, that
            study is resumed; the study and options given must then be the same (or none).
        realizations: realizations per combination (an integer >= 1; default the
            study's).
        subset: keep only some values of axes: ``{"mu": [0, 0.3], "k_t": 1.0}`` or
            ``["mu=0,0.3"]`` (axis name or deck key), as ``--subset``.
        particles: material particles per sample (an integer >= 1), in a box scaled by
            sqrt(N / N_base) each way, as ``--particles``.
        set: overrides of the base deck, ``{"loading.eps_max": 0.05}`` or
            ``["loading.eps_max=0.05"]`` (deck keys and units, as ``--set``).
        backend: ``"auto"`` (CUDA when a device is usable, else the CPU), ``"cpu"`` or
            ``"cuda"``.
        threads: CPU threads in all (an integer >= 1; None: all cores). Results do not
            depend on it.
        gpus: the GPUs, ``"all"`` or ordinals ``"0,1"`` (implies CUDA; default device 0).
        shard: run only shard I of N, ``"I/N"`` or ``(I, N)`` with 1 <= I <= N (runs whose
            index k has k mod N = I - 1); ``bdem study merge`` joins the shard folders.
        retry_failed: run again the runs that failed (by default a failed run is kept
            failed: runs are deterministic).
        progress: show progress (tqdm's bar over the runs when installed, else the lines of
            ``bdem study run`` on stderr); False is silent.

    Returns:
        A dict: ``name``, ``dir`` (the folder), ``runs`` (in the study), ``shard`` and
        ``shard_runs`` (None without a shard), ``done_before``, ``failed_kept``,
        ``to_run`` (this call's plan), ``runs_done``, ``runs_failed`` (this call),
        ``failed_total`` (failed now or kept), ``complete`` (runs complete in the
        folder), ``wall_s`` (s), ``backend`` (``"cpu"`` or ``"cuda"``), ``device``,
        ``stopped`` (False), ``results`` and ``report`` (paths of ``results.csv`` and
        ``report.md``, None for a shard) and ``figures`` (their files). Read the table
        with :func:`study_results`. Failed runs raise nothing: they are stored as failed
        (``study_status(out)["failed"]`` has their errors) and a ``RuntimeWarning`` says
        how many.

    Raises:
        StudyError: a study, option or folder refused (naming the key or option, the
            value and what is allowed), e.g. a study name that is neither embedded nor a
            file, or ``out`` holding another study; the message is the one ``bdem study
            run`` prints, with the options named as this function's arguments
            (``subset={"mu": 0.7}`` where the command line says ``--subset mu``).
        BackendError: ``backend="cuda"`` (or ``gpus``) without a usable device.
        RunFailed: finished runs that could not be stored, or tables not built.
        KeyboardInterrupt: Ctrl-C: no run is started after it, the runs under way finish
            and are stored (on the CPU; on CUDA the batch on the device finishes), no table
            is built, and the folder is resumable (``study(out=out)`` or ``bdem study run
            --out``).
    """
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise StudyError(f"threads = {threads!r}: allowed an integer >= 1, or None for all cores")
    for name, value in (("realizations", realizations), ("particles", particles)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise StudyError(f"{name} = {value!r}: allowed an integer >= 1, or None for the study's")
    report = _StudyProgress() if progress else None
    try:
        result = _study(
            os.fspath(spec_or_name) if spec_or_name is not None else None,
            Path(out) if out is not None else None,
            realizations,
            _subsets(subset),
            particles,
            _sets(set),
            backend,
            threads,
            gpus,
            _shard(shard),
            retry_failed,
            report,
        )
    finally:
        if report is not None:
            report.close()
    result["dir"] = Path(result["dir"])
    for k in ("results", "report"):
        if result[k] is not None:
            result[k] = Path(result[k])
    result["figures"] = [Path(f) for f in result["figures"]]
    if result["failed_total"]:
        warnings.warn(
            f"{result['failed_total']} runs of the study failed (bdem.study_status({str(result['dir'])!r})"
            "['failed'] has their errors)",
            RuntimeWarning,
            stacklevel=2,
        )
    return result


def study_status(out: Union[str, os.PathLike], shard: Union[None, str, Tuple[int, int]] = None) -> Dict[str, Any]:
    """What is done in a study folder, as ``bdem study status`` tells it, as a dict:
    ``name``, ``dir``, ``shard`` (``"I/N"`` or None), ``total`` (runs of the study, or of
    the shard), ``done`` (complete), ``percent_done``, ``failed`` (a list of dicts ``id``,
    ``error``, ``wall_s``, ``backend``), ``pending`` (ids of the runs neither complete nor
    failed, in run order), ``checkpoints`` (pending id -> ``compression_step``,
    ``eps_yy`` of the checkpoint it goes on from), ``run_wall_s`` (s, the complete runs'
    wall times summed), ``validity_limited`` (id -> final eps_yy of the complete runs that
    stopped at the contact law's validity limit) and ``sessions`` (the calls that ran it:
    ``id``, ``backend``, ``device``, ``host``, ``runs_planned``, ``runs_done``,
    ``runs_failed``, ``wall_s``, ...). ``bdem study status --counts`` prints ``done``,
    ``total``, ``len(failed)``, ``len(pending)``.

    ``shard``: ``"I/N"`` or ``(I, N)``, that shard's runs only. Raises
    ``FileNotFoundError`` when ``out`` holds no study.
    """
    st = _study_status(Path(out), _shard(shard))
    st["dir"] = Path(st["dir"])
    return st


def validate(
    peer: str,
    cases: Optional[Sequence[str]] = None,
    references: Optional[Union[str, os.PathLike]] = None,
    *,
    cases_dir: Optional[Union[str, os.PathLike]] = None,
    binary: Optional[Union[str, os.PathLike]] = None,
    report: Optional[Union[str, os.PathLike]] = None,
    frame: bool = False,
):
    """Compares bdem with a peer code on the cross-code validation cases
    (validation/README.md), as ``bdem validate PEER`` does, and returns the table of
    checks.

    Args:
        peer: ``"liggghts"`` (LIGGGHTS-PUBLIC 3.8.0) or ``"yade"`` (YADE 2023.02a).
        cases: case names of ``cases_dir`` (or paths to ``.toml`` files); None: all.
        references: a folder of the peer's stored outputs (``reference_inputs/liggghts``,
            ``reference_inputs/yade``): their sha256 checked against ``PROVENANCE.md``,
            the inputs bdem generates now checked equal to the stored ones, and the stored
            outputs compared; no peer binary needed. None: the peer runs live.
        cases_dir: the folder of case files (default ``validation/cases/PEER``, relative
            to the working directory: run from the repository root, or give it).
        binary: the peer's binary for a live run (default ``BDEM_LIGGGHTS`` /
            ``BDEM_YADE``, else ``liggghts`` / ``yade`` on PATH).
        report: a folder to write the report into (``REPORT/PEER/`` with ``report.txt``,
            ``results.csv``, each case's files and plots, and ``REPORT/VERIFICATION.md``),
            as ``bdem validate --report``; None writes nothing (a live run works in a
            temporary folder).
        frame: return a pandas DataFrame (needs pandas) instead of a list of dicts.

    Returns:
        One row per check, in case order, with the columns of the report's
        ``results.csv``: ``case``, ``quantity`` (what was compared, with the particle and
        the worst step where it applies), ``bdem`` and ``peer`` (the values, in the
        quantity's unit), ``error`` (relative, or for bound checks the worse of the two
        values), ``criterion`` (``relative``, ``at_most``, ``at_least`` or ``info``),
        ``limit`` (the tolerance, bound or threshold; NaN for ``info``) and ``pass``
        (bool). A failed check raises nothing: ``all(r["pass"] for r in rows)`` is what
        ``bdem validate`` exits 0 on. The GIL is released meanwhile; Ctrl-C is seen when
        it returns.

    Raises:
        ValueError: an unknown peer.
        ValidationError: a case refused, the peer's binary missing (live), stored
            references stale or altered, a file not read or written.
    """
    rows, _against = _validate(
        peer,
        list(cases) if cases is not None else None,
        Path(references) if references is not None else None,
        Path(cases_dir) if cases_dir is not None else None,
        Path(binary) if binary is not None else None,
        Path(report) if report is not None else None,
    )
    if frame:
        return _pandas().DataFrame(rows, columns=["case", "quantity", "bdem", "peer", "error", "criterion", "limit", "pass"])
    return rows
