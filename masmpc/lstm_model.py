"""The paper's LSTM baseline, its predictor: a sliding-window LSTM one-step predictor and its training.

The paper compares its MASMPC with "control results performed on predictions made from long short-term
memory (LSTM) networks" (section 3, citing Zhang et al. 2019): trained on the same 200 paths of 1 s at
1 kHz as the identifier, "a sliding window of length 20 with 10 hidden states", Adam with a learning rate
of 0.001 and 1000 epochs. Those are the defaults here. PyTorch is an optional extra (``pip install -e
'.[lstm]'``); it is imported inside the functions, so ``import masmpc.lstm`` works without it and the
functions raise :class:`TorchMissingError` (an :class:`ImportError`) with the install hint.

The predictor (:func:`train_lstm`, :class:`LSTMModel`)::

    x_{k+1} = x_k + dx_mean + dx_std * W h_w,     h_w = LSTM((z_{k-w+1}, ..., z_k)),   z_j = (x_j, u_j)

with ``u_j`` the control held over ``[t_j, t_{j+1})`` (so the window contains the control acting over the
predicted step), the LSTM started from a zero state at the start of every window (a window is one training
sample) and ``W`` a linear read-out of its last hidden state. Decisions:

* **Normalisation.** The inputs ``x`` and ``u`` are standardised by the mean and standard deviation of the
  training paths (per channel; a constant channel keeps a scale of 1); the target is the increment
  ``x_{k+1} - x_k`` standardised by its training mean and std (the residual form: at small steps the next
  state is almost the current one).
* **Model step.** ``stride`` samples of the data per model step (model step ``stride * dt``); the control
  over a model step is the mean of the data's controls over it. ``stride = 1`` is the data rate. A window
  of 20 model steps has to fit in one training path: at 1 kHz and 1 s, ``stride <= 47``.
* **Validation.** A fraction of the paths (not of the windows: neighbouring windows share 19 samples) is
  held out. :attr:`LSTMModel.validation_error` is the held-out one-step mean-squared error per state divided
  by the state's variance over the held-out paths; :attr:`LSTMModel.persistence_error` is the same figure
  for the persistence predictor ``x_{k+1} = x_k``, so their ratio is the skill the network learned.
* **Precision.** float32 inside the network; the arrays returned are float64.

The controllers on it are in :mod:`masmpc.lstm`.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ._smpc_checks import as_float_array
from .errors import IdentificationError

__all__ = ["LSTM_INSTALL_HINT", "LSTMModel", "TorchMissingError", "import_torch", "lstm_available",
           "torch_threads", "train_lstm"]

LSTM_INSTALL_HINT = "the LSTM baseline needs PyTorch: pip install -e '.[lstm]'"


class TorchMissingError(ImportError):
    """PyTorch is not installed; the message says how to install the ``lstm`` extra."""


def import_torch():
    """Import torch or raise :class:`TorchMissingError` with :data:`LSTM_INSTALL_HINT`."""
    try:
        import torch
    except ImportError as exc:  # includes sys.modules["torch"] = None
        raise TorchMissingError(LSTM_INSTALL_HINT) from exc
    return torch


def lstm_available() -> bool:
    """True when PyTorch can be imported (the LSTM baseline can run)."""
    try:
        import_torch()
    except TorchMissingError:
        return False
    return True


@contextlib.contextmanager
def torch_threads(torch, n: int):
    """Run torch on ``n`` intra-op threads, restoring the previous setting afterwards."""
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _network(torch, n_in: int, hidden: int, n_out: int):
    """The LSTM and its linear read-out of the last hidden state, as one module."""

    class _Net(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lstm = torch.nn.LSTM(n_in, hidden, batch_first=True)
            self.head = torch.nn.Linear(hidden, n_out)

        def forward(self, z):  # (B, w, n_in) -> (B, n_out)
            return self.head(self.lstm(z)[0][:, -1])

    return _Net()


def _readonly(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


# --------------------------------------------------------------------------- the predictor
@dataclass(frozen=True)
class LSTMModel:
    """A trained sliding-window LSTM one-step predictor (see the module docstring for the model).

    Attributes
    ----------
    dt : float
        Model step (s, or the data's time unit): ``stride`` times the data's sample interval.
    stride : int
        Data samples per model step.
    window, hidden : int
        Window length in model steps; LSTM hidden states.
    n_states, n_controls : int
        ``m`` and ``q`` (``q = 0`` for a model without input).
    x_mean, x_std : ndarray, shape (m,)
        Input normalisation of the states (units of x).
    u_mean, u_std : ndarray, shape (q,)
        Input normalisation of the controls (units of u).
    dx_mean, dx_std : ndarray, shape (m,)
        Normalisation of the one-step increment (units of x).
    train_loss, validation_loss : ndarray, shape (epochs,)
        Mean squared error of the standardised increment per epoch, on the training and held-out windows.
    validation_error, persistence_error : ndarray, shape (m,)
        Held-out one-step MSE of the network and of ``x_{k+1} = x_k``, each divided by the state's variance
        over the held-out paths (dimensionless).
    n_train, n_validation : int
        Training and held-out windows.
    train_time : float
        Seconds of wall time of the training.
    epochs, lr, batch_size : int, float, int
        The training options.
    """

    dt: float
    stride: int
    window: int
    hidden: int
    n_states: int
    n_controls: int
    x_mean: np.ndarray
    x_std: np.ndarray
    u_mean: np.ndarray
    u_std: np.ndarray
    dx_mean: np.ndarray
    dx_std: np.ndarray
    train_loss: np.ndarray
    validation_loss: np.ndarray
    validation_error: np.ndarray
    persistence_error: np.ndarray
    n_train: int
    n_validation: int
    train_time: float
    epochs: int
    lr: float
    batch_size: int
    net: object = field(repr=False, compare=False)

    # ------------------------------------------------------------------ torch-side helpers
    def norm_tensors(self, torch):
        """The normalisation arrays (``x_mean`` .. ``dx_std``) as float32 tensors, a dict by attribute name."""
        f = torch.float32
        return {k: torch.tensor(np.asarray(getattr(self, k)), dtype=f)
                for k in ("x_mean", "x_std", "u_mean", "u_std", "dx_mean", "dx_std")}

    def rollout_tensors(self, torch, xw, us, n_steps: int, norm):
        """Recursive prediction in torch.

        ``xw`` (B, w, m) the window of states, ``us`` (B, w - 1 + n_steps, q) the controls from the first
        window state on; returns (B, n_steps, m). Differentiable with respect to ``us``.
        """
        w = self.window
        xn = (xw - norm["x_mean"]) / norm["x_std"]
        un = (us - norm["u_mean"]) / norm["u_std"]
        last = xw[:, -1]
        out = []
        for j in range(n_steps):
            z = torch.cat([xn, un[:, j:j + w]], dim=-1) if self.n_controls else xn
            nxt = last + norm["dx_mean"] + norm["dx_std"] * self.net(z)
            out.append(nxt)
            last = nxt
            xn = torch.cat([xn[:, 1:], ((nxt - norm["x_mean"]) / norm["x_std"])[:, None]], dim=1)
        return torch.stack(out, dim=1)

    def check_windows(self, x_window, u_window, u_future, n_steps, error=IdentificationError):
        """The arguments of :meth:`predict` checked: ``(x_window, controls from the first window state on,
        steps to predict)``; ``error`` is the exception type raised."""
        m, q, w = self.n_states, self.n_controls, self.window
        x_window = as_float_array(x_window, "x_window", error=error)
        if x_window.ndim < 2 or x_window.shape[-2:] != (w, m) or not np.all(np.isfinite(x_window)):
            raise error(f"x_window: expected finite values of shape (..., {w}, {m}) (the last {w} states, the "
                        f"current one last), got shape {x_window.shape}")
        lead = x_window.shape[:-2]
        if q == 0:
            if u_window is not None or u_future is not None:
                raise error("u_window, u_future: the model has no control input; pass None")
            if not (isinstance(n_steps, int | np.integer) and n_steps >= 1):
                raise error(f"n_steps: expected an integer >= 1 for a model without input, got {n_steps!r}")
            return x_window, np.zeros(lead + (w - 1 + int(n_steps), 0)), int(n_steps)
        u_window = as_float_array(u_window, "u_window", error=error) if u_window is not None else None
        if u_window is None or u_window.shape[-2:] != (w - 1, q) or not np.all(np.isfinite(u_window)):
            raise error(f"u_window: expected finite values of shape (..., {w - 1}, {q}) (the controls between "
                        f"consecutive window states), got "
                        f"{None if u_window is None else u_window.shape}")
        u_future = as_float_array(u_future, "u_future", error=error) if u_future is not None else None
        if u_future is None or u_future.ndim < 2 or u_future.shape[-1] != q or not np.all(np.isfinite(u_future)):
            raise error(f"u_future: expected finite values of shape (..., h, {q}) (the control over each "
                        f"predicted step), got {None if u_future is None else u_future.shape}")
        if n_steps is not None and n_steps != u_future.shape[-2]:
            raise error(f"n_steps: expected None or u_future's length {u_future.shape[-2]}, got {n_steps!r}")
        try:
            us = np.concatenate([np.broadcast_to(u_window, lead + (w - 1, q)),
                                 np.broadcast_to(u_future, lead + u_future.shape[-2:])], axis=-2)
        except ValueError:
            raise error(f"u_window, u_future: leading shapes {u_window.shape[:-2]} and {u_future.shape[:-2]} do "
                        f"not broadcast to x_window's {lead}") from None
        return x_window, us, int(u_future.shape[-2])

    def predict(self, x_window, u_window=None, u_future=None, *, n_steps: int | None = None) -> np.ndarray:
        """Recursive multi-step prediction from a window of past states.

        Parameters
        ----------
        x_window : array_like, shape (..., window, m)
            The last ``window`` states at the model step, the current state last (units of x).
        u_window : array_like, shape (..., window - 1, q)
            The controls held between consecutive window states (None for a model without input).
        u_future : array_like, shape (..., h, q)
            The control over each predicted step, starting with the one held from the current state.
        n_steps : int, optional
            Steps to predict for a model without input (else ``h``).

        Returns
        -------
        ndarray, shape (..., h, m)
            Predicted states at the next ``h`` model steps.
        """
        torch = import_torch()
        xw, us, h = self.check_windows(x_window, u_window, u_future, n_steps)
        lead = xw.shape[:-2]
        with torch_threads(torch, 1), torch.no_grad():
            norm = self.norm_tensors(torch)
            xt = torch.as_tensor(xw.reshape((-1,) + xw.shape[-2:]), dtype=torch.float32)
            ut = torch.as_tensor(us.reshape((-1,) + us.shape[-2:]), dtype=torch.float32)
            out = self.rollout_tensors(torch, xt, ut, h, norm).double().numpy()
        return out.reshape(lead + (h, self.n_states))

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """Options, normalisation, training record and weights as plain lists (JSON-ready)."""
        scalars = ("dt", "stride", "window", "hidden", "n_states", "n_controls", "n_train", "n_validation",
                   "train_time", "epochs", "lr", "batch_size")
        arrays = ("x_mean", "x_std", "u_mean", "u_std", "dx_mean", "dx_std", "train_loss", "validation_loss",
                  "validation_error", "persistence_error")
        out = {k: getattr(self, k) for k in scalars}
        out.update({k: np.asarray(getattr(self, k)).tolist() for k in arrays})
        out["weights"] = {k: v.detach().double().numpy().tolist() for k, v in self.net.state_dict().items()}
        return out

    @classmethod
    def from_dict(cls, data: dict) -> LSTMModel:
        """Inverse of :meth:`to_dict` (needs PyTorch)."""
        torch = import_torch()
        try:
            kw = {k: v for k, v in data.items() if k != "weights"}
            net = _network(torch, int(kw["n_states"]) + int(kw["n_controls"]), int(kw["hidden"]),
                           int(kw["n_states"]))
            net.load_state_dict({k: torch.as_tensor(np.asarray(v), dtype=torch.float32)
                                 for k, v in data["weights"].items()})
        except (KeyError, TypeError, RuntimeError) as exc:
            raise IdentificationError(f"data: expected a dict from LSTMModel.to_dict, got one that fails: "
                                      f"{exc}") from None
        net.eval()
        for k in ("x_mean", "x_std", "u_mean", "u_std", "dx_mean", "dx_std", "train_loss", "validation_loss",
                  "validation_error", "persistence_error"):
            kw[k] = _readonly(kw[k])
        for k in ("stride", "window", "hidden", "n_states", "n_controls", "n_train", "n_validation", "epochs",
                  "batch_size"):
            kw[k] = int(kw[k])
        return cls(**kw, net=net)


def _windows(xs: np.ndarray, us: np.ndarray, w: int):
    """Sliding windows: features (N, w, m + q), current states (N, m), next states (N, m)."""
    z = np.concatenate([xs[:, :-1], us], axis=-1)  # (P, K, m + q): state and the control leaving it
    feats = np.lib.stride_tricks.sliding_window_view(z, w, axis=1)  # (P, K - w + 1, m + q, w)
    feats = np.moveaxis(feats, -1, -2).reshape(-1, w, z.shape[-1])
    cur = xs[:, w - 1:-1].reshape(-1, xs.shape[-1])
    nxt = xs[:, w:].reshape(-1, xs.shape[-1])
    return feats, cur, nxt


def train_lstm(x, dt: float, *, u=None, window: int = 20, hidden: int = 10, epochs: int = 1000,
               lr: float = 1e-3, batch_size: int = 256, validation: float = 0.2, stride: int = 1,
               rng=0) -> LSTMModel:
    """Train the sliding-window LSTM one-step predictor on an ensemble (the paper's LSTM baseline).

    Parameters
    ----------
    x : array_like, shape (n_paths, n_steps + 1, m)
        State paths sampled every ``dt`` (e.g. 200 paths of 1 s at 1 kHz).
    dt : float
        Sample interval of ``x`` (s).
    u : array_like, shape (n_paths, n_steps, q), optional
        Control held over each sample interval; None for a model without input.
    window : int
        Sliding-window length in model steps (paper: 20).
    hidden : int
        LSTM hidden states (paper: 10).
    epochs : int
        Passes over the training windows (paper: 1000).
    lr : float
        Adam's learning rate (paper: 0.001).
    batch_size : int
        Windows per Adam step (the paper does not say; 256 by default).
    validation : float
        Fraction of the paths held out, ``0 < validation < 1``.
    stride : int
        Data samples per model step (model step ``stride * dt``).
    rng : numpy.random.Generator or int
        Weight initialisation, the held-out paths and the order of the windows.

    Returns
    -------
    LSTMModel

    Raises
    ------
    TorchMissingError
        PyTorch is not installed.
    IdentificationError
        Bad shapes or options.
    """
    torch = import_torch()
    x = np.asarray(x, dtype=float)
    if x.ndim != 3 or x.shape[1] < 2 or not np.all(np.isfinite(x)):
        raise IdentificationError(f"x: expected finite values of shape (n_paths, n_steps + 1, m), got shape "
                                  f"{x.shape}")
    n_paths, n1, m = x.shape
    if not (isinstance(dt, int | float | np.floating) and math.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt: expected a finite number > 0 (s), got {dt!r}")
    if u is None:
        u = np.zeros((n_paths, n1 - 1, 0))
    u = np.asarray(u, dtype=float)
    if u.ndim != 3 or u.shape[:2] != (n_paths, n1 - 1) or not np.all(np.isfinite(u)):
        raise IdentificationError(f"u: expected finite values of shape ({n_paths}, {n1 - 1}, q), got shape "
                                  f"{u.shape}")
    q = u.shape[-1]
    for name, val in (("window", window), ("hidden", hidden), ("epochs", epochs), ("batch_size", batch_size),
                      ("stride", stride)):
        if not (isinstance(val, int | np.integer) and not isinstance(val, bool) and val >= 1):
            raise IdentificationError(f"{name}: expected an integer >= 1, got {val!r}")
    if not (isinstance(lr, int | float) and math.isfinite(lr) and lr > 0):
        raise IdentificationError(f"lr: expected a finite number > 0, got {lr!r}")
    if not (isinstance(validation, int | float) and 0 < validation < 1):
        raise IdentificationError(f"validation: expected a fraction of the paths in (0, 1), got {validation!r}")
    n_val = int(round(validation * n_paths))
    if n_val < 1 or n_val >= n_paths:
        raise IdentificationError(f"validation: {validation!r} of {n_paths} paths leaves {n_val} held out and "
                                  f"{n_paths - n_val} for training; both need at least one path")
    k_steps = (n1 - 1) // stride
    if k_steps < window:
        raise IdentificationError(f"window: expected at most {k_steps} model steps (a path of {n1 - 1} samples "
                                  f"at stride {stride}), got {window}; lower the stride or the window")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    xs = x[:, :k_steps * stride + 1:stride]
    us = u[:, :k_steps * stride].reshape(n_paths, k_steps, stride, q).mean(axis=2)
    perm = gen.permutation(n_paths)
    val_idx, tr_idx = np.sort(perm[:n_val]), np.sort(perm[n_val:])

    def spread(a):
        flat = a.reshape(-1, a.shape[-1])
        s = flat.std(axis=0)
        return flat.mean(axis=0), np.where(s > 0, s, 1.0)

    x_mean, x_std = spread(xs[tr_idx])
    u_mean, u_std = spread(us[tr_idx]) if q else (np.zeros(0), np.ones(0))
    f_tr, c_tr, n_tr = _windows(xs[tr_idx], us[tr_idx], window)
    f_va, c_va, n_va = _windows(xs[val_idx], us[val_idx], window)
    dx_mean, dx_std = spread(n_tr - c_tr)
    scale = np.concatenate([x_std, u_std])
    centre = np.concatenate([x_mean, u_mean])

    def tensors(f, c, n):
        return (torch.as_tensor((f - centre) / scale, dtype=torch.float32),
                torch.as_tensor((n - c - dx_mean) / dx_std, dtype=torch.float32))

    z_tr, y_tr = tensors(f_tr, c_tr, n_tr)
    z_va, y_va = tensors(f_va, c_va, n_va)
    seed = int(gen.integers(2 ** 62))
    t0 = time.perf_counter()
    with torch_threads(torch, 1), torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = _network(torch, m + q, hidden, m)
        opt = torch.optim.Adam(net.parameters(), lr=lr)
        n = z_tr.shape[0]
        train_loss, val_loss = np.empty(epochs), np.empty(epochs)
        for e in range(epochs):
            order = torch.as_tensor(gen.permutation(n))
            total = 0.0
            for b in range(0, n, batch_size):
                idx = order[b:b + batch_size]
                opt.zero_grad()
                loss = torch.mean((net(z_tr[idx]) - y_tr[idx]) ** 2)
                loss.backward()
                opt.step()
                total += float(loss.detach()) * idx.shape[0]
            train_loss[e] = total / n
            with torch.no_grad():
                val_loss[e] = float(torch.mean((net(z_va) - y_va) ** 2))
        net.eval()
        with torch.no_grad():
            pred = c_va + dx_mean + dx_std * net(z_va).double().numpy()
    train_time = time.perf_counter() - t0
    var = xs[val_idx].reshape(-1, m).var(axis=0)
    var = np.where(var > 0, var, 1.0)
    if not np.all(np.isfinite(train_loss)):
        raise IdentificationError(f"the training diverged (non-finite loss at epoch "
                                  f"{int(np.flatnonzero(~np.isfinite(train_loss))[0])}); lower lr ({lr!r})")
    return LSTMModel(
        dt=float(dt) * stride, stride=int(stride), window=int(window), hidden=int(hidden), n_states=m,
        n_controls=q, x_mean=_readonly(x_mean), x_std=_readonly(x_std), u_mean=_readonly(u_mean),
        u_std=_readonly(u_std), dx_mean=_readonly(dx_mean), dx_std=_readonly(dx_std),
        train_loss=_readonly(train_loss), validation_loss=_readonly(val_loss),
        validation_error=_readonly(((pred - n_va) ** 2).mean(axis=0) / var),
        persistence_error=_readonly(((c_va - n_va) ** 2).mean(axis=0) / var),
        n_train=int(n), n_validation=int(z_va.shape[0]), train_time=train_time, epochs=int(epochs),
        lr=float(lr), batch_size=int(batch_size), net=net)
