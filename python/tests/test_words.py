"""What a Python user reads: refusals name the Python arguments (``backend="cuda"``,
``subset={"mu": 0.7}``, ``allow_unstable_dt=True``), never the command line's options
(``--backend``, ``--subset``); the exceptions are ``bdem.DeckError`` and its siblings, in
the module users import them from; ``dir(bdem)`` is the package's API; a ``frame`` form
without pandas says how to install it."""

import ctypes
import pickle
import re
import sys
import traceback

import pytest

import bdem

EXCEPTIONS = ["BackendError", "DeckError", "InstabilityError", "RunFailed", "StudyError", "ValidationError"]

# A command-line option: two dashes and a letter at the start of a word.
CLI_OPTION = re.compile(r"(?<![\w-])--[a-z]")


def assert_python_words(message):
    assert not CLI_OPTION.search(message), message


def cuda_driver_loads():
    try:
        ctypes.CDLL("libcuda.so.1")
        return True
    except OSError:
        return False


@pytest.mark.skipif(cuda_driver_loads(), reason="a CUDA driver is here: backend=\"cuda\" may run")
def test_backend_cuda_without_a_device_names_the_argument():
    with pytest.raises(bdem.BackendError) as e:
        bdem.run("small", backend="cuda", progress=False)
    m = str(e.value)
    assert m.startswith(
        'backend="cuda": no usable CUDA device 0 (use backend="cpu", or backend="auto" to fall back to the CPU): '
    ), m
    assert_python_words(m)


def test_gpus_with_the_cpu_names_both_arguments(tmp_path):
    with pytest.raises(bdem.BackendError) as e:
        bdem.study("paper", tmp_path / "x", backend="cpu", gpus="0", progress=False)
    assert str(e.value) == 'gpus="0" needs the CUDA backend: give backend="cuda" (or "auto"), or leave gpus out'


@pytest.mark.parametrize(
    "options, says",
    [
        (dict(shard="3/2"), '`shard="3/2"` is not allowed: I in 1..=2 for N = 2'),
        (dict(subset={"mu": [0.7]}), '`subset={"mu": 0.7}` is not allowed: one of 0, 0.1, 0.3, 0.5'),
        (dict(subset={"mu": "x"}), '`subset={"mu": "x"}` is not allowed: a number, one of 0, 0.1, 0.3, 0.5'),
        (dict(subset=["mu"]), '`subset=["mu"]` is not allowed: AXIS=V1,V2,... with AXIS an axis name or its deck key'),
        (dict(subset={"nosuch": 1}), '`subset=["nosuch=1"]` is not allowed: AXIS one of: d_crit'),
        (dict(realizations=20000), "`realizations=20000` is not allowed: 1..=10000"),
        (dict(particles=1), "`particles=1` is not allowed: 2 or more"),
        (dict(set={"sample.seed": 3}), '`set=["sample.seed=3"]` is not allowed: any key but sample.seed'),
        (dict(set={"contact.mu.x": 1}), 'base deck (preset:paper): set=["contact.mu.x=1"]: `contact.mu` is not a section'),
    ],
)
def test_study_options_are_named_as_arguments(tmp_path, options, says):
    with pytest.raises(bdem.StudyError) as e:
        bdem.study("paper", tmp_path / "x", progress=False, **options)
    assert str(e.value).startswith(says), str(e.value)
    assert_python_words(str(e.value))
    assert not (tmp_path / "x").exists()


def test_a_study_that_is_no_study_is_named_as_the_argument(tmp_path):
    with pytest.raises(bdem.StudyError) as e:
        bdem.study("nosuch", tmp_path / "x", progress=False)
    assert str(e.value) == (
        '`spec_or_name="nosuch"` is not allowed: an embedded study (paper) or the path of a study file'
    )
    with pytest.raises(bdem.StudyError, match=re.escape('`shard="0/2"` is not allowed')):
        bdem.study_status(tmp_path, shard="0/2")


def test_a_folder_of_another_study_says_how_to_resume_from_python(tmp_path):
    out = tmp_path / "one"
    tiny = dict(particles=200, realizations=1, subset={"d_crit": 0.03, "k_t": 1, "mu": 0})
    with pytest.raises(KeyboardInterrupt):
        # the plan is written, then the callback stops the study before its run
        def stop(event, text, ended, of):
            raise KeyboardInterrupt

        bdem._bdem.study("paper", out, 1, ["d_crit=0.03", "k_t=1", "mu=0"], 200, [], "cpu", 1, None, None, False, stop)
    with pytest.raises(bdem.StudyError) as e:
        bdem.study("paper", out, **dict(tiny, particles=300), progress=False)
    m = str(e.value)
    assert "holds another study" in m and f'resume it with `bdem.study(out="{out}")`' in m, m
    assert m.endswith("and no study options, or give another out="), m
    assert_python_words(m)


def test_the_progress_lines_of_a_study_name_arguments(tmp_path):
    events = []

    def stop_at_plan(event, text, ended, of):
        events.append((event, text))
        if event == "plan":
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        bdem._bdem.study("paper", tmp_path / "s", 1, ["d_crit=0.03", "k_t=1", "mu=0"], 200, [], "auto", 1, None, None,
                         False, stop_at_plan)
    plan = [t for k, t in events if k == "plan"]
    assert plan and "(kept; retry_failed=True runs them again)" in plan[0], events
    if not cuda_driver_loads():
        assert events[0][0] == "fallback", events  # auto: the CPU, and why
    for kind, text in events:
        assert_python_words(text)
        if kind == "fallback":
            assert text.startswith('backend="auto": no usable CUDA device 0, using the CPU ('), text


def test_an_unstable_time_step_names_allow_unstable_dt(root):
    deck = bdem.Deck.from_toml(root / "tests" / "decks" / "bad" / "unstable_dt.toml")
    with pytest.raises(bdem.DeckError) as e:
        bdem.run(deck, progress=False)
    assert str(e.value).endswith("Lower it, or pass allow_unstable_dt=True to run anyway"), str(e.value)
    assert_python_words(str(e.value))


def test_a_bad_set_names_the_call():
    d = bdem.Deck.preset("small")
    with pytest.raises(bdem.DeckError) as e:
        d.set("version.x", 1)
    assert str(e.value) == "deck preset:small refused: set('version.x', 1): `version` is not a section"
    with pytest.raises(bdem.DeckError, match=re.escape("set('', 'x'): empty key")):
        d.set("", "x")


def test_validation_refusals_name_the_arguments(root, tmp_path):
    with pytest.raises(bdem.ValidationError) as e:
        bdem.validate("yade", cases_dir=tmp_path / "no-cases")
    assert "(run from the repository root or give cases_dir=)" in str(e.value), str(e.value)
    with pytest.raises(bdem.ValidationError) as e:
        bdem.validate("yade", ["oblique"], cases_dir=root / "validation" / "cases" / "yade", binary=tmp_path / "no-yade")
    assert "give its path with binary= or env BDEM_YADE" in str(e.value), str(e.value)
    # a shell command in a hint is no option of bdem's: kept as written
    assert "apt-get install --no-install-recommends yade" in str(e.value)


@pytest.mark.parametrize("name", EXCEPTIONS)
def test_exceptions_belong_to_bdem(name):
    cls = getattr(bdem, name)
    assert cls.__module__ == "bdem" and cls.__qualname__ == name
    assert repr(cls) == f"<class 'bdem.{name}'>"
    assert cls is getattr(bdem._bdem, name)
    line = traceback.format_exception_only(cls, cls("why"))[-1]
    assert line == f"bdem.{name}: why\n"
    back = pickle.loads(pickle.dumps(cls("why")))
    assert type(back) is cls and str(back) == "why"


def test_dir_lists_the_api_only():
    def api(names):
        return sorted(n for n in names if not (n.startswith("__") and n.endswith("__")))

    assert api(dir(bdem)) == api(bdem.__all__)
    for n in ["Any", "Dict", "List", "Optional", "os", "sys", "np", "csv", "json", "warnings", "Path", "annotations"]:
        assert n not in dir(bdem), n
    for n in bdem.__all__:
        assert getattr(bdem, n) is not None, n
    assert "__version__" in dir(bdem) and "__doc__" in dir(bdem)


def tiny_run():
    files = {"stress_strain.csv": "eps_yy,step\n0e0,0\n1e-3,10\n", "breaks.csv": "step\n", "summary.json": "{}"}
    return bdem.Run(files, None)


def test_frames_without_pandas_say_how_to_install_it(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` fails, as where it is missing
    (tmp_path / "results.csv").write_text("run_id,sigma_c_pa\na,1e6\n")
    for call in [lambda: tiny_run().curve_frame(), lambda: bdem.study_results(tmp_path, frame=True)]:
        with pytest.raises(ImportError) as e:
            call()
        assert type(e.value) is ImportError, type(e.value)
        assert "pip install pandas" in str(e.value)
    assert list(bdem.study_results(tmp_path)) == ["run_id", "sigma_c_pa"]
