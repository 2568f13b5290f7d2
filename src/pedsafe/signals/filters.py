"""SAE J211/1 channel frequency class (CFC) filters.

The filter is the one defined in SAE J211/1 (MAR1995, revised 2007) Appendix C: a 2-pole
Butterworth low-pass digital filter designed by the pre-warped bilinear transform, run once forward
and once backward over the data, which gives a 4-pole, phaseless (zero phase shift) filter.

For a sample period ``T`` (s) and a class ``CFC`` (Hz)::

    wd = 2*pi*CFC*2.0775
    wa = tan(wd*T/2)                   # J211 writes sin(wd*T/2)/cos(wd*T/2)
    a0 = wa**2 / (1 + sqrt(2)*wa + wa**2);  a1 = 2*a0;  a2 = a0
    b1 = -2*(wa**2 - 1) / (1 + sqrt(2)*wa + wa**2)
    b2 = (-1 + sqrt(2)*wa - wa**2) / (1 + sqrt(2)*wa + wa**2)
    Y[t] = a0*X[t] + a1*X[t-1] + a2*X[t-2] + b1*Y[t-1] + b2*Y[t-2]

The forward+backward magnitude is ``|H(f)| = 1 / (1 + (tan(pi*f*T)/wa)**4)`` (closed form of the
squared bilinear Butterworth response), so the gain at ``f = CFC`` is -0.45 dB and the -3 dB point is
at 5/3 CFC for a sample rate well above the class (2.0775 = (5/3) / (sqrt(2) - 1)**(1/4)).

Start-up transients: J211/1 asks for the data to be extended at both ends before filtering. We
extend by an odd reflection about each end sample (``2*x[0] - x[k]``; the same at the end) over
:data:`PAD_DURATION_S` = 10 ms and start each pass from the filter's steady state for the first
padded sample; the padding is removed after filtering. See ``docs/equations/signals.md``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig

from ..errors import InputError
from .channel import Channel, uniform_step_tolerance

__all__ = [
    "CFC_CLASSES",
    "DESIGN_FACTOR",
    "MIN_SAMPLES_PER_CFC",
    "PAD_DURATION_S",
    "J211Coefficients",
    "j211_coefficients",
    "min_sample_rate",
    "pad_samples",
    "cfc_gain",
    "cfc_filter",
    "filter_channel",
]

#: Channel frequency classes of SAE J211/1 Table 1, Hz.
CFC_CLASSES: tuple[int, ...] = (60, 180, 600, 1000)

#: J211/1 Appendix C: design frequency wd = 2*pi*CFC*2.0775 (rad/s). 2.0775 = (5/3)/(sqrt(2)-1)^(1/4)
#: places the -3 dB point of the forward+backward (4-pole) pass at 5/3 CFC.
DESIGN_FACTOR = 2.0775

#: Minimum sample rate as a multiple of the CFC (= fH of J211/1 Table 1). J211/1 (digital data
#: processing) asks for a sample rate of at least ten times fH where only simple reconstruction
#: software is used; Altair's J211-1 (1995) ``saefilt95`` ("fs should be at least 10 times cfc")
#: and FlexPro (>= 600 Hz, 1.8, 6, 10 kHz for CFC 60, 180, 600, 1000) use the same limit. At 10 x CFC, wd*T/2 = 0.653 rad (< pi/2, the bilinear limit) and the filter still
#: lies inside the J211 magnitude corridor (tests/signals/test_filters.py::test_corridor).
MIN_SAMPLES_PER_CFC = 10.0

#: Length of the end extension, s. SAE J211/1 recommends at least 10 ms of extension at each end
#: (as quoted in the Altair HyperGraph ``saefilt95`` manual). 10 ms is also >= 5.5 time constants of
#: the slowest class: the 2-pole CFC 60 filter's poles decay as exp(-2*pi*2.0775*60/sqrt(2) * t),
#: i.e. a time constant of 1.8 ms, so a start-up transient is below exp(-5.5) = 0.4 % after 10 ms.
PAD_DURATION_S = 0.010



class J211Coefficients(tuple):
    """The five J211/1 Appendix C coefficients ``(a0, a1, a2, b1, b2)`` (dimensionless).

    A plain tuple subclass with named access; ``b1``, ``b2`` carry J211's sign convention
    (``Y[t] = ... + b1*Y[t-1] + b2*Y[t-2]``), so the scipy denominator is ``[1, -b1, -b2]``.
    """

    __slots__ = ()

    def __new__(cls, a0: float, a1: float, a2: float, b1: float, b2: float):
        return super().__new__(cls, (a0, a1, a2, b1, b2))

    a0 = property(lambda self: self[0])
    a1 = property(lambda self: self[1])
    a2 = property(lambda self: self[2])
    b1 = property(lambda self: self[3])
    b2 = property(lambda self: self[4])

    @property
    def numerator(self) -> np.ndarray:
        """scipy ``b`` array ``[a0, a1, a2]``."""
        return np.array([self[0], self[1], self[2]])

    @property
    def denominator(self) -> np.ndarray:
        """scipy ``a`` array ``[1, -b1, -b2]``."""
        return np.array([1.0, -self[3], -self[4]])


def _check_cfc(cfc) -> int:
    ok = isinstance(cfc, int | float | np.integer | np.floating) and not isinstance(cfc, bool)
    if not ok or float(cfc) not in CFC_CLASSES:
        raise InputError("cfc", cfc, "one of " + ", ".join(map(str, CFC_CLASSES)) + " (SAE J211/1)")
    return int(cfc)


def _check_sample_rate(sample_rate, cfc: int) -> float:
    if isinstance(sample_rate, bool) or not isinstance(
        sample_rate, int | float | np.integer | np.floating
    ):
        raise InputError("sample_rate", sample_rate, "a finite number of Hz")
    fs = float(sample_rate)
    need = min_sample_rate(cfc)
    if not math.isfinite(fs) or fs < need:
        raise InputError(
            "sample_rate",
            sample_rate,
            f">= {need:g} Hz for CFC {cfc} (at least {MIN_SAMPLES_PER_CFC:g} x CFC, SAE J211/1); "
            "use a lower class or resample",
        )
    return fs


def min_sample_rate(cfc: int) -> float:
    """Lowest sample rate accepted for class ``cfc``, Hz (``MIN_SAMPLES_PER_CFC * cfc``)."""
    return MIN_SAMPLES_PER_CFC * _check_cfc(cfc)


def pad_samples(sample_rate: float) -> int:
    """Number of samples of end extension at ``sample_rate`` (Hz): ``ceil(PAD_DURATION_S * fs)``."""
    # round first so that 10 ms at 10 kHz is exactly 100 samples, not 101 from float noise
    return int(math.ceil(round(PAD_DURATION_S * float(sample_rate), 9)))


def j211_coefficients(sample_rate: float, cfc: int) -> J211Coefficients:
    """J211/1 Appendix C coefficients of the 2-pole section.

    Parameters
    ----------
    sample_rate : float
        Sample rate, Hz (at least ``10 * cfc``).
    cfc : int
        Channel frequency class, one of 60, 180, 600, 1000.

    Returns
    -------
    J211Coefficients
        ``(a0, a1, a2, b1, b2)``.
    """
    cfc = _check_cfc(cfc)
    fs = _check_sample_rate(sample_rate, cfc)
    return _coefficients(1.0 / fs, cfc)


def _coefficients(T: float, cfc: int) -> J211Coefficients:
    wd = 2.0 * math.pi * cfc * DESIGN_FACTOR
    wa = math.sin(wd * T / 2.0) / math.cos(wd * T / 2.0)
    den = 1.0 + math.sqrt(2.0) * wa + wa**2
    a0 = wa**2 / den
    b1 = -2.0 * (wa**2 - 1.0) / den
    b2 = (-1.0 + math.sqrt(2.0) * wa - wa**2) / den
    return J211Coefficients(a0, 2.0 * a0, a0, b1, b2)


def cfc_gain(frequency, sample_rate: float, cfc: int) -> np.ndarray:
    """Closed-form magnitude of the forward+backward J211 filter (linear, not dB).

    ``|H(f)| = 1 / (1 + (tan(pi*f/fs) / wa)**4)`` for ``0 <= f < fs/2``.

    Parameters
    ----------
    frequency : array_like
        Frequencies, Hz.
    sample_rate : float
        Sample rate, Hz.
    cfc : int
        Channel frequency class.
    """
    cfc = _check_cfc(cfc)
    fs = _check_sample_rate(sample_rate, cfc)
    f = np.asarray(frequency, dtype=float)
    wa = math.tan(math.pi * cfc * DESIGN_FACTOR / fs)
    return 1.0 / (1.0 + (np.tan(np.pi * f / fs) / wa) ** 4)


def cfc_filter(x, sample_rate: float, cfc: int) -> np.ndarray:
    """Filter samples with the SAE J211/1 CFC filter (4-pole phaseless Butterworth).

    Parameters
    ----------
    x : array_like
        Samples on a uniform time base, shape ``(n,)`` or ``(n, ...)``; filtered along axis 0.
        Any unit; the output has the same unit.
    sample_rate : float
        Sample rate, Hz. Must be at least ``10 * cfc`` (:data:`MIN_SAMPLES_PER_CFC`).
    cfc : int
        Channel frequency class, one of 60, 180, 600, 1000 (SAE J211/1).

    Returns
    -------
    ndarray
        Filtered samples, same shape as ``x``.

    Raises
    ------
    InputError
        Unknown ``cfc``; ``sample_rate`` too low for the class; non-finite samples; a record with
        no more samples than the 10 ms end extension needs (``x``).

    Notes
    -----
    Each end is extended by an odd reflection over 10 ms (:data:`PAD_DURATION_S`), the 2-pole
    recursion is run forward and then backward, each pass starting from the steady state of its
    first sample, and the extension is removed. A constant or a straight line passes unchanged.

    Examples
    --------
    A 10 Hz signal with a 2 kHz ripple, sampled at 10 kHz: CFC 180 keeps the signal and removes
    the ripple (away from the ends, where the odd reflection keeps the end samples):

    >>> import numpy as np
    >>> from pedsafe.signals import cfc_filter
    >>> t = np.arange(0.0, 0.1, 1e-4)
    >>> slow = np.sin(2 * np.pi * 10.0 * t)
    >>> noisy = slow + 0.2 * np.sin(2 * np.pi * 2000.0 * t)
    >>> y = cfc_filter(noisy, 10_000.0, 180)
    >>> print(f"{np.abs(noisy - slow)[100:-100].max():.3f} -> {np.abs(y - slow)[100:-100].max():.4f}")
    0.190 -> 0.0001
    >>> cfc_filter(noisy, 1000.0, 180)
    Traceback (most recent call last):
    ...
    pedsafe.errors.InputError: sample_rate: got 1000.0; allowed: >= 1800 Hz for CFC 180 ...
    """
    cfc = _check_cfc(cfc)
    fs = _check_sample_rate(sample_rate, cfc)
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        raise InputError("x", "a scalar", "an array of samples, shape (n,) or (n, ...)")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(k) for k in np.argwhere(bad)[0])
        raise InputError(f"x[{', '.join(map(str, idx))}]", float(arr[idx]), "finite numbers")
    npad = pad_samples(fs)
    n = arr.shape[0]
    if n <= npad:
        raise InputError(
            "x",
            f"{n} samples",
            f"more than {npad} samples (the {PAD_DURATION_S * 1e3:g} ms end extension at {fs:g} Hz)",
        )
    return _filtfilt_j211(arr, _coefficients(1.0 / fs, cfc), npad)


def _filtfilt_j211(x: np.ndarray, c: J211Coefficients, npad: int) -> np.ndarray:
    b, a = c.numerator, c.denominator
    # odd reflection about the end samples (J211/1: extend the data at both ends)
    head = 2.0 * x[:1] - x[npad:0:-1]
    tail = 2.0 * x[-1:] - x[-2:-npad - 2:-1]
    xp = np.concatenate([head, x, tail], axis=0)
    zi = _sig.lfilter_zi(b, a).reshape((2,) + (1,) * (x.ndim - 1))
    y, _ = _sig.lfilter(b, a, xp, axis=0, zi=zi * xp[:1])          # forward pass
    y = y[::-1]
    y, _ = _sig.lfilter(b, a, y, axis=0, zi=zi * y[:1])            # backward pass
    return np.ascontiguousarray(y[::-1][npad:npad + x.shape[0]])


def filter_channel(ch: Channel, cfc: int) -> Channel:
    """Return ``ch`` filtered with the SAE J211/1 class ``cfc`` (same name, unit and time base).

    Raises
    ------
    InputError
        If the channel's time base is not uniform (J211 filters assume a constant sample
        interval), or as :func:`cfc_filter`.
    """
    if not isinstance(ch, Channel):
        raise InputError("ch", type(ch).__name__, "a pedsafe.signals.Channel")
    d = np.diff(ch.time)
    dev = np.abs(d - d.mean())
    tol = uniform_step_tolerance(ch.time, d.mean())
    if np.any(dev > tol):
        i = int(np.argmax(dev))
        raise InputError(
            f"{ch.name}.time[{i + 1}]",
            float(ch.time[i + 1]),
            f"a uniform time base (constant dt = {d.mean():.6g} s to {tol:.3g} s; "
            f"here dt = {d[i]:.6g} s); J211 filters assume constant dt, resample first",
        )
    try:
        y = cfc_filter(ch.values, ch.sample_rate, cfc)
    except InputError as exc:
        if exc.field == "x":
            raise InputError(f"{ch.name}", exc.value, exc.allowed) from None
        if exc.field == "sample_rate":
            raise InputError(f"{ch.name}.sample_rate", exc.value, exc.allowed) from None
        raise
    return ch.with_values(y)
