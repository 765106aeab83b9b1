"""ninapro-mat: NinaPro MATLAB files (variable `glove`, 22 raw CyberGlove II channels), read isolated."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.glove.channels import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish
from gist_sim.glove.recording import MAX_VALUES, GloveRecording
from gist_sim.glove.text import RECORDING
from gist_sim.paths import REPO_ROOT

#: NinaPro publishes DB2-DB9 resampled to 2 kHz; DB1 is 100 Hz (pass rate_hz=100).
NINAPRO_RATE_HZ = 2000.0
#: Seconds the isolated MATLAB reader may take (scipy parses a 512 MB file in well under a minute).
MAT_READ_TIMEOUT_S = 300.0
#: MATLAB classes `scipy.io.whosmat` reports for a dense real or complex numeric matrix.
MAT_NUMERIC_CLASSES = frozenset(
    {"double", "single", "logical", *(f"{s}int{b}" for s in ("", "u") for b in (8, 16, 32, 64))}
)


def _read_mat_glove(path: Path, data: bytes) -> np.ndarray:
    """The 'glove' variable of a MATLAB file's bytes, its class and size checked before it is read."""
    import scipy.io

    stream = io.BytesIO(data)
    try:
        variables = {name: (shape, kind) for name, shape, kind in scipy.io.whosmat(stream)}
        if "glove" not in variables:
            raise GloveDataError(
                f"{path}: no variable 'glove' (it has {', '.join(sorted(variables)) or 'none'})"
            )
        shape, kind = variables["glove"]
        if kind not in MAT_NUMERIC_CLASSES or len(shape) != 2:
            raise GloveDataError(
                f"{path}: 'glove' is a MATLAB {kind} of shape {shape}; it must be a dense 2-D "
                "numeric matrix (frames x 22)"
            )
        if np.prod(shape, dtype=float) > MAX_VALUES:
            raise GloveDataError(
                f"{path}: 'glove' has shape {shape}; at most {MAX_VALUES} values are supported"
            )
        stream.seek(0)
        glove = scipy.io.loadmat(stream, variable_names=["glove"])["glove"]
    except GloveDataError:
        raise
    except Exception as error:  # scipy's parser fails in many ways on a damaged file
        hint = "; a v7.3 file must be re-saved with save(..., '-v7')" if b"MATLAB 7.3" in data[:128] else ""
        raise GloveDataError(f"{path}: not a readable MATLAB file ({error}){hint}") from None
    if not isinstance(glove, np.ndarray) or glove.dtype.kind not in "biuf":
        raise GloveDataError(
            f"{path}: 'glove' holds {getattr(glove, 'dtype', type(glove))}; it must be real numbers"
        )
    return glove


def _mat_child() -> None:
    """The isolated MATLAB reader: file bytes on stdin, 'glove' (.npy) on stdout, an error on stderr."""
    warnings.simplefilter("ignore")
    try:
        glove = _read_mat_glove(Path(sys.argv[1]), sys.stdin.buffer.read())
    except GloveDataError as error:
        sys.stderr.write(str(error))
        sys.exit(2)
    np.save(sys.stdout.buffer, glove, allow_pickle=False)


def _load_mat_isolated(path: Path) -> np.ndarray:
    """`_read_mat_glove` in a child process: scipy's compiled MATLAB parser crashes the process
    (SIGSEGV) on some damaged files (e.g. an invalid data-type tag), which must be a one-line error."""
    data = validate.read_bytes(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError)
    search = [str(REPO_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    command = [sys.executable, "-c", "from gist_sim.glove.ninapro import _mat_child; _mat_child()", str(path)]
    try:
        done = subprocess.run(
            command, input=data, capture_output=True, timeout=MAT_READ_TIMEOUT_S, check=False,
            env={**os.environ, "PYTHONPATH": os.pathsep.join(search)},
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        raise GloveDataError(f"{path}: reading the MATLAB file took over {MAT_READ_TIMEOUT_S:g} s") from None
    if done.returncode == 2:
        raise GloveDataError(done.stderr.decode("utf-8", errors="replace").strip())
    if done.returncode != 0:
        raise GloveDataError(
            f"{path}: not a readable MATLAB file (scipy's reader died with status {done.returncode}); "
            "re-save it with save(..., '-v7')"
        )
    return np.load(io.BytesIO(done.stdout), allow_pickle=False)


def read_ninapro_mat(path: Path, request: Request) -> GloveRecording:
    """NinaPro `.mat`: variable `glove`, the 22 raw CyberGlove II channels (read by scipy.io)."""
    glove = _load_mat_isolated(path)
    values = glove.astype(np.float64)
    if values.ndim != 2 or values.shape[1] != len(CYBERGLOVE_CHANNELS):
        raise GloveDataError(
            f"{path}: 'glove' has shape {values.shape}; expected (frames, 22) CyberGlove channels"
        )
    return finish(
        path,
        values,
        [f"frame {i}" for i in range(values.shape[0])],
        request,
        channels=CYBERGLOVE_CHANNELS,
        units=request.units or "raw",
        fmt="ninapro-mat",
        channel_map=dict(CYBERGLOVE_MAP),
        rate_hz=NINAPRO_RATE_HZ,
    )
