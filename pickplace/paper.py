"""The paper's reference numbers, in one place: its scale, Table 1, Table 2 and the text's figures.

Kumar et al., "Object Detection and Recognition for a Pick and Place Robot" (`../shared/paper/`).
Embedded so that nothing needs the shared folder at run time; `tests/test_paper.py` checks the two
tables against the paper's CSVs whenever they are present.
"""

from __future__ import annotations

from collections.abc import Sequence

# --- scale (eq. 1-2 and 12) --------------------------------------------------------------------

PX_PER_CM_96DPI = 96 / 2.54  # 37.7952755906: one pixel at 96 DPI, the paper's eq. 12 factor
# Eq. 1-2 print 37.875275591: 96/2.54 + 0.08, almost certainly a typo. Using it for the frame
# and 2.54/96 for the centimetres (as the paper does) is a 0.21 % scale error, 0.6 mm at 30 cm.
PAPER_PX_PER_CM = 37.875275591
PAPER_CM_PER_PX = 0.0264583333  # eq. 12, = 2.54/96

# --- Table 1: 5-fold cross-validation accuracy (%) of the 400-H-2 MLP --------------------------

MODEL_NO = {"resize": 1, "center": 2}  # the paper's Model 1 and Model 2 (section VI)
TABLE1: dict[tuple[str, int], float] = {
    ("resize", 25): 99.33333,
    ("resize", 30): 99.66667,
    ("resize", 40): 99.00000,
    ("resize", 50): 98.66667,
    ("resize", 70): 99.00000,
    ("center", 25): 99.00000,
    ("center", 30): 98.00000,
    ("center", 40): 98.66667,
    ("center", 50): 98.66667,
    ("center", 70): 98.66667,
}
# The model the paper chose and its CV accuracy (%): Model 1, 25 hidden neurons, 99.33 %.
TABLE1_CHOICE: tuple[str, int] = ("resize", 25)
TABLE1_CHOICE_ACCURACY = TABLE1[TABLE1_CHOICE]

# --- Table 2: final results per scene ----------------------------------------------------------

# As printed (`table2_final_results.csv`: 29 of its 32 scenes):
# scene, capacitors, non_capacitors, fe_accuracy, tp, tn, overall_accuracy.
TABLE2: tuple[tuple[int, int, int, float, int, int, float], ...] = (
    (1, 6, 4, 1.0, 4, 2, 0.6),
    (2, 3, 0, 1.0, 2, 1, 1.0),
    (3, 0, 6, 1.0, 0, 6, 1.0),
    (4, 12, 13, 0.36, 6, 3, 1.0),
    (5, 25, 3, 0.57, 16, 0, 1.0),
    (6, 7, 8, 0.8, 4, 7, 0.916667),
    (7, 9, 0, 1.0, 1, 3, 0.444444),
    (8, 13, 5, 0.83, 11, 0, 0.733333),
    (9, 1, 6, 0.57, 1, 3, 1.0),
    (10, 6, 12, 0.5, 3, 5, 0.888889),
    (11, 8, 1, 1.0, 4, 1, 0.555556),
    (12, 5, 0, 1.0, 3, 2, 1.0),
    (13, 10, 0, 0.9, 8, 0, 0.888889),
    (14, 7, 1, 1.0, 5, 3, 1.0),
    (15, 6, 0, 1.0, 3, 0, 0.5),
    (16, 58, 0, 1.0, 40, 0, 0.689655),
    (17, 0, 13, 0.38, 0, 5, 1.0),
    (18, 0, 6, 0.5, 0, 2, 0.666667),
    (19, 10, 7, 0.59, 6, 4, 1.0),
    (20, 4, 3, 0.86, 3, 2, 0.833333),
    (21, 12, 0, 0.83, 10, 0, 1.0),
    (22, 24, 0, 0.67, 14, 2, 1.0),
    (23, 2, 1, 1.0, 1, 2, 1.0),
    (24, 18, 17, 0.6, 10, 11, 1.0),
    (25, 4, 0, 1.0, 3, 0, 0.75),
    (26, 8, 9, 1.0, 6, 5, 0.647059),
    (27, 1, 0, 1.0, 1, 0, 1.0),
    (28, 6, 7, 1.0, 4, 6, 0.769231),
    (29, 6, 5, 1.0, 1, 5, 0.545455),
)

# Totals of those 29 rows (`table2_totals(TABLE2)`, checked by a test). Found per scene is
# round(fe_accuracy * objects), the paper printing FE to 2 decimals; every row then gives back its
# printed overall accuracy as (TP + TN) / found. Note the pooled totals sit well below the text's
# figures (TEXT): the text's FE 83.6 % is closer to the mean of the scenes' FE (82.6 %).
TABLE2_TOTALS: dict[str, float] = {
    "scenes": 29,
    "capacitors": 271,
    "non_capacitors": 127,
    "objects": 398,
    "found": 308,
    "tp": 170,
    "tn": 80,
    "fe_accuracy": 308 / 398,
    "classifier_accuracy": 250 / 308,
    "whole_system_accuracy": 250 / 398,
    "fe_accuracy_scene_mean": 23.96 / 29,
}

# --- the text's figures (section X, results) ---------------------------------------------------

TEXT: dict[str, float] = {
    "fe_accuracy": 0.836443,  # 83.6 %
    "classifier_accuracy": 0.9933,  # 99.33 %
    "whole_system_accuracy": 0.827162,  # 82.7 %
}


def table2_totals(rows: Sequence[Sequence[float]]) -> dict[str, float]:
    """Pooled totals of Table 2 rows `(scene, caps, non_caps, fe, tp, tn, overall)`."""
    objects = [int(r[1]) + int(r[2]) for r in rows]
    found = sum(round(float(r[3]) * n) for r, n in zip(rows, objects, strict=True))
    right = sum(int(r[4]) + int(r[5]) for r in rows)
    return {
        "scenes": len(rows),
        "capacitors": sum(int(r[1]) for r in rows),
        "non_capacitors": sum(int(r[2]) for r in rows),
        "objects": sum(objects),
        "found": found,
        "tp": sum(int(r[4]) for r in rows),
        "tn": sum(int(r[5]) for r in rows),
        "fe_accuracy": found / sum(objects),
        "classifier_accuracy": right / found,
        "whole_system_accuracy": right / sum(objects),
        "fe_accuracy_scene_mean": sum(float(r[3]) for r in rows) / len(rows),
    }
