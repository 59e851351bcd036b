"""The LSTM baseline (masmpc.lstm) without PyTorch: the message names the extra. The trained-model tests are in
``tests/acceptance/test_lstm_baseline.py``."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from masmpc.lstm import (
    LSTM_INSTALL_HINT,
    TorchMissingError,
    lstm_available,
    train_lstm,
)


def test_missing_torch_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)  # makes `import torch` raise ImportError
    assert not lstm_available()
    x = np.zeros((4, 101, 2))
    with pytest.raises(TorchMissingError) as info:
        train_lstm(x, 1e-3)
    assert str(info.value) == LSTM_INSTALL_HINT
    assert "pip install -e '.[lstm]'" in str(info.value)
    assert isinstance(info.value, ImportError)
