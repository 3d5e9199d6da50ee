"""Type stubs of the extension module `bdem._bdem` (python/src/lib.rs, study.rs, validate.rs)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

__version__: str

class DeckError(ValueError):
    """A deck was refused: the message names the key, the value and what is allowed."""

class InstabilityError(RuntimeError):
    """The watchdog stopped a run: what was detected and its likely cause."""

class BackendError(RuntimeError):
    """The backend asked for cannot run (no CUDA device, an unknown name)."""

class RunFailed(RuntimeError):
    """A run failed for another reason (packing, a file not written)."""

class Deck:
    """A deck: TOML text, the overrides applied in order, the resolved and validated deck."""

    @staticmethod
    def preset(name: str) -> "Deck": ...
    @staticmethod
    def from_toml(path: Union[str, PathLike]) -> "Deck": ...
    @staticmethod
    def from_str(text: str) -> "Deck": ...
    def set(self, key: str, value: Union[bool, int, float, str]) -> "Deck":
        """Sets a key as `--set key=value` does; DeckError (deck unchanged) if refused."""
    def get(self, key: str) -> Any:
        """A dotted key's value, or a section as a dict; KeyError if absent."""
    def to_toml(self) -> str: ...
    def hash(self) -> str:
        """sha256 (hex) of the resolved deck: the deck_hash of summaries and studies."""
    def check(self) -> Dict[str, Any]:
        """dt_s, bound_s, fraction_of_bound, stable, bound, settle_max, relax_max,
        compression, h0_m (m), particle_steps."""
    @property
    def overrides(self) -> List[str]: ...
    @property
    def origin(self) -> str: ...
    def copy(self) -> "Deck": ...

def presets() -> List[Tuple[str, str]]: ...
def run(
    deck: Deck,
    out: Optional[Union[str, PathLike]] = None,
    backend: str = "auto",
    threads: Optional[int] = None,
    progress: Optional[Callable[[str, int, int, str], Any]] = None,
    allow_unstable_dt: bool = False,
) -> Tuple[str, str, str]:
    """(stress_strain.csv, breaks.csv, summary.json) as text; with `out`, the run folder."""

class StudyError(ValueError):
    """A study or a study option was refused: the key or option, the value, what is allowed."""

class ValidationError(RuntimeError):
    """A validation could not be made (a case refused, the peer missing, stale references)."""

def study(
    study: Optional[str] = None,
    out: Optional[Union[str, PathLike]] = None,
    realizations: Optional[int] = None,
    subset: List[str] = ...,
    particles: Optional[int] = None,
    set: List[str] = ...,
    backend: str = "auto",
    threads: Optional[int] = None,
    gpus: Optional[str] = None,
    shard: Optional[str] = None,
    retry_failed: bool = False,
    progress: Optional[Callable[[str, str, int, int], Any]] = None,
) -> Dict[str, Any]:
    """Runs or resumes a study (`bdem study run`); progress(event, text, ended, of)."""

def study_status(out: Union[str, PathLike], shard: Optional[str] = None) -> Dict[str, Any]:
    """The status of a study folder (`bdem study status`)."""

def validate(
    peer: str,
    cases: Optional[List[str]] = None,
    references: Optional[Union[str, PathLike]] = None,
    cases_dir: Optional[Union[str, PathLike]] = None,
    binary: Optional[Union[str, PathLike]] = None,
    report: Optional[Union[str, PathLike]] = None,
) -> Tuple[List[Dict[str, Any]], str]:
    """(one dict per check, what bdem was compared against)."""
