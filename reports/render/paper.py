"""The papers' reported figures, shown beside ours in every table of a report.

Examples
--------
>>> paper_figure("mambo", "tsnn")["accuracy"]
96.0
>>> paper_figure(None, "wavelet_lstm", "wavelet_lstm[x+y]")["text"]
'91.33 % (x+y)'
"""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER", "PAPER_AXES", "paper_figure"]

#: The papers' reported figures, by (scenario, detector type); ``None`` scenario = any.
PAPER: dict[tuple[str | None, str], dict[str, Any]] = {
    ("mambo", "tsnn"): {
        "text": "96 % acc, 9.63 % FA, 0 % missed (quad, 200 Hz)",
        "accuracy": 96.0,
        "false_alarm": 9.63,
        "missed": 0.0,
    },
    ("hexacopter", "tsnn"): {
        "text": "detection 93 %, 6.87 % FA, 0 missed; identification front 100 / side "
        "91.11 / back 97.25 % (hexa, 10 Hz)",
        "detection": 93.0,
        "false_alarm": 6.87,
        "missed": 0.0,
        "recall": {"front": 100.0, "side": 91.11, "back": 97.25},
    },
    (None, "tsnn"): {"text": "93-96 % (quad 96 %, hexa 93 %)", "accuracy": 96.0},
    (None, "tsnn_signal"): {"text": "79.6 % (signal-CCF ablation)", "accuracy": 79.6},
    (None, "wavelet_lstm"): {"text": "96 % (x+y+z axes)", "accuracy": 96.0},
    (None, "bp"): {"text": "65 % (BP on 24 wavelet features)", "accuracy": 65.0},
}

#: The wavelet-LSTM axis-fusion study as reported (accuracy, %).
PAPER_AXES = {"x": 75.0, "x+y": 91.33, "x+y+z": 96.0}


def paper_figure(scenario: str | None, dtype: str, name: str = "") -> dict[str, Any]:
    """The paper's reported figure for a detector type on a scenario ({} when none)."""
    if dtype == "wavelet_lstm" and "[" in name:
        axes = name[name.index("[") + 1 : name.rindex("]")]
        if axes in PAPER_AXES:
            return {"text": f"{PAPER_AXES[axes]:g} % ({axes})", "accuracy": PAPER_AXES[axes]}
    return dict(PAPER.get((scenario, dtype)) or PAPER.get((None, dtype)) or {})
