"""The paper's CNN-LSTM acceleration estimator (Stolero & Klein) in PyTorch.

Input [B, 3, N]: the last N DVL velocities (body FRD, m/s), normalised per
channel. Conv1d(3 → filters, kernel 3, padding 1) → LeakyReLU(0.01) →
MaxPool1d(3) → 2 stacked LSTM(32) → FC(32 → hidden) → LeakyReLU(0.01) →
FC(hidden → 3), de-normalised to m/s² in body FRD. The paper does not give N
or the filter count; defaults here: N = 10 samples (10 s at 1 Hz), 64 filters,
hidden 32. The checkpoint stores the weights, this configuration and the
input/label normalisation.
"""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import numpy as np
import torch
from torch import nn

from auvsim import jsonio


@dataclasses.dataclass
class CNNLSTMConfig:
    window: int = 10
    filters: int = 64
    lstm_hidden: int = 32
    lstm_layers: int = 2
    fc_hidden: int = 32
    mask_channel: bool = False  # a 4th input channel: 1 where a DVL sample is valid

    def __post_init__(self):
        if self.window < 3:
            raise ValueError(f"CNN-LSTM window must be >= 3 (conv + max-pool 3), got {self.window}")


class CNNLSTM(nn.Module):
    def __init__(self, cfg: CNNLSTMConfig):
        super().__init__()
        self.cfg = cfg
        c_in = 4 if cfg.mask_channel else 3
        self.conv = nn.Conv1d(c_in, cfg.filters, kernel_size=3, padding=1)
        self.act = nn.LeakyReLU(0.01)
        self.pool = nn.MaxPool1d(3, ceil_mode=True)
        self.lstm = nn.LSTM(cfg.filters, cfg.lstm_hidden, num_layers=cfg.lstm_layers, batch_first=True)
        self.fc1 = nn.Linear(cfg.lstm_hidden, cfg.fc_hidden)
        self.fc2 = nn.Linear(cfg.fc_hidden, 3)

    def forward(self, x):  # x [B, C, N]
        h = self.pool(self.act(self.conv(x)))  # [B, F, ceil(N/3)]
        out, _ = self.lstm(h.transpose(1, 2))  # [B, L, H]
        return self.fc2(self.act(self.fc1(out[:, -1])))

    def freeze_front(self):
        """Freeze the convolution and the first LSTM layer (for fine-tuning)."""
        for p in self.conv.parameters():
            p.requires_grad = False
        for name, p in self.lstm.named_parameters():
            if name.endswith("_l0"):
                p.requires_grad = False


class CNNLSTMEstimator:
    """A CNN-LSTM with its normalisation, behind the estimator interface."""

    def __init__(
        self,
        cfg: CNNLSTMConfig,
        model: CNNLSTM | None = None,
        x_mean=None,
        x_std=None,
        y_mean=None,
        y_std=None,
        name: str = "cnn_lstm",
        seed: int = 0,
    ):
        self.cfg = cfg
        if model is None:  # seeded initialisation, without touching the global generator
            with torch.random.fork_rng():
                torch.manual_seed(seed)
                model = CNNLSTM(cfg)
        self.model = model
        self.window = cfg.window
        self.name = name
        self.x_mean = np.zeros(3) if x_mean is None else np.asarray(x_mean, float)
        self.x_std = np.ones(3) if x_std is None else np.asarray(x_std, float)
        self.y_mean = np.zeros(3) if y_mean is None else np.asarray(y_mean, float)
        self.y_std = np.ones(3) if y_std is None else np.asarray(y_std, float)

    def set_normalisation(self, X, valid, y):
        """Per-channel input and per-axis label statistics from training windows."""
        v = X[valid]
        self.x_mean, self.x_std = v.mean(0), np.maximum(v.std(0), 1e-6)
        self.y_mean, self.y_std = y.mean(0), np.maximum(y.std(0), 1e-6)

    def inputs(self, X, valid) -> torch.Tensor:
        """Normalised network input [M, C, N] from windows (invalid samples -> 0 after normalising)."""
        n = self.window
        X, valid = X[:, -n:], valid[:, -n:]
        z = np.where(valid[..., None], (X - self.x_mean) / self.x_std, 0.0).transpose(0, 2, 1)
        if self.cfg.mask_channel:
            z = np.concatenate([z, valid[:, None, :].astype(float)], axis=1)
        return torch.from_numpy(z.astype(np.float32))

    def targets(self, y) -> torch.Tensor:
        return torch.from_numpy(((y - self.y_mean) / self.y_std).astype(np.float32))

    #: a mask-channel model abstains on windows with fewer valid samples than this
    min_valid_mask = 2

    def predict(self, X, t, valid, batch: int = 4096):
        """Accelerations [M, 3] (m/s², body FRD). Without a mask channel the model abstains when
        any sample of its window is invalid; with one, when fewer than min_valid_mask are valid."""
        n = self.window
        if self.cfg.mask_channel:
            ok = valid[:, -n:].sum(1) >= self.min_valid_mask
        else:
            ok = valid[:, -n:].all(1)
        ok &= np.isfinite(np.where(valid[:, -n:, None], X[:, -n:], 0.0)).all((1, 2))
        out = np.full((len(X), 3), np.nan)
        if ok.any():
            self.model.eval()
            with torch.no_grad():
                xin = self.inputs(X[ok], valid[ok])
                pred = torch.cat([self.model(xin[i : i + batch]) for i in range(0, len(xin), batch)]).numpy()
            out[ok] = pred * self.y_std + self.y_mean
        return out, ok

    def state(self) -> dict:
        return {
            "config": dataclasses.asdict(self.cfg),
            "state_dict": self.model.state_dict(),
            "x_mean": self.x_mean.tolist(),
            "x_std": self.x_std.tolist(),
            "y_mean": self.y_mean.tolist(),
            "y_std": self.y_std.tolist(),
            "name": self.name,
        }

    def save(self, path, **extra):
        """A weights-only checkpoint: the state_dict's tensors plus plain data (numbers, strings,
        lists, dicts; numpy values converted), so that `load` never needs to unpickle objects."""
        state = self.state()
        weights = state.pop("state_dict")
        torch.save({**jsonio.clean({**state, **extra}), "state_dict": weights}, path)

    @classmethod
    def load(cls, path) -> "CNNLSTMEstimator":
        """Read a checkpoint with torch's weights-only unpickler: tensors and plain data only, so a
        file handed in cannot run code; anything else is refused by name (ValueError)."""
        if not Path(path).is_file():
            raise FileNotFoundError(f"checkpoint {path} does not exist")
        try:
            ck = torch.load(path, map_location="cpu", weights_only=True)
        except pickle.UnpicklingError as exc:
            text = str(exc)
            why = text.partition("WeightsUnpickler error:")[2].strip().split(". ")[0].split("\n")[0] or "unreadable"
            if "Unsupported global" in text:
                raise ValueError(
                    f"{path}: refused: the checkpoint holds objects other than tensors and plain data, "
                    f"which weights-only loading does not run ({why})"
                ) from None
            raise ValueError(f"{path}: not a readable checkpoint ({why})") from None
        except Exception as exc:  # a truncated file, or something else than a torch checkpoint
            raise ValueError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
        if not isinstance(ck, dict):
            raise ValueError(f"{path}: not a CNN-LSTM checkpoint (a {type(ck).__name__})")
        for key in ("config", "state_dict", "x_mean", "x_std", "y_mean", "y_std"):
            if key not in ck:
                raise ValueError(f"{path}: not a CNN-LSTM checkpoint (missing {key!r})")
        known = {f.name for f in dataclasses.fields(CNNLSTMConfig)}
        if not isinstance(ck["config"], dict) or set(ck["config"]) - known:
            raise ValueError(f"{path}: 'config' must be a dict with keys among {sorted(known)}")
        for key in ("x_mean", "x_std", "y_mean", "y_std"):
            v = np.asarray(ck[key], dtype=object)
            try:
                v = v.astype(float)
            except (TypeError, ValueError):
                v = None
            if v is None or v.shape != (3,) or not np.isfinite(v).all() or (key.endswith("std") and (v <= 0).any()):
                raise ValueError(f"{path}: {key!r} must be 3 finite numbers{' > 0' if key.endswith('std') else ''}")
        try:
            cfg = CNNLSTMConfig(**ck["config"])
            est = cls(cfg, None, ck["x_mean"], ck["x_std"], ck["y_mean"], ck["y_std"], str(ck.get("name", "cnn_lstm")))
            est.model.load_state_dict(ck["state_dict"])
        except (TypeError, ValueError, RuntimeError) as exc:
            first = str(exc).strip().splitlines()[0]
            raise ValueError(f"{path}: the weights do not fit the CNN-LSTM its config describes ({first})") from None
        est.checkpoint = ck
        return est
