"""The paper's numbers (pickplace/paper.py): the tables equal its CSVs, the totals add up."""

import csv
import math
from pathlib import Path

import pytest

from pickplace.paper import (
    MODEL_NO,
    TABLE1,
    TABLE1_CHOICE_ACCURACY,
    TABLE2,
    TABLE2_TOTALS,
    TEXT,
    table2_totals,
)

PAPER = Path(__file__).resolve().parents[2] / "shared" / "paper"
TABLE1_CSV = PAPER / "table1_cross_validation.csv"
PAPER_CSV = PAPER / "table2_final_results.csv"


def test_paper_totals_are_those_of_the_table():
    assert table2_totals(TABLE2) == pytest.approx(TABLE2_TOTALS)
    for scene, caps, non, fe, tp, tn, overall in TABLE2:
        found = round(fe * (caps + non))  # how the totals rebuild found from 2-decimal FE
        assert (tp + tn) / found == pytest.approx(overall, abs=1e-6), scene


@pytest.mark.skipif(not PAPER_CSV.is_file(), reason="the paper's CSV is not beside the repo")
def test_embedded_paper_table_equals_the_csv():
    with PAPER_CSV.open() as f:
        rows = [
            (
                int(r["scene"]),
                int(r["capacitors"]),
                int(r["non_capacitors"]),
                float(r["fe_accuracy"]),
                int(r["tp"]),
                int(r["tn"]),
                float(r["overall_accuracy"]),
            )
            for r in csv.DictReader(f)
        ]
    assert rows == list(TABLE2)
    assert table2_totals(rows) == pytest.approx(TABLE2_TOTALS)


@pytest.mark.skipif(not TABLE1_CSV.is_file(), reason="the paper's CSV is not beside the repo")
def test_embedded_table1_equals_the_csv():
    method = {n: m for m, n in MODEL_NO.items()}
    with TABLE1_CSV.open() as f:
        rows = {
            (method[int(r["model"])], int(r["hidden_neurons"])): float(r["accuracy_percent"])
            for r in csv.DictReader(f)
        }
    assert rows == TABLE1


def test_the_text_figures_as_the_paper_prints_them():
    assert f"{TABLE1_CHOICE_ACCURACY:.2f}" == "99.33"
    assert f"{100 * TEXT['classifier_accuracy']:.2f}" == "99.33"
    assert f"{100 * TEXT['fe_accuracy']:.1f}" == "83.6"
    assert f"{100 * TEXT['whole_system_accuracy']:.1f}" == "82.7"
    assert math.isclose(TABLE2_TOTALS["fe_accuracy_scene_mean"], 0.826, abs_tol=5e-4)
