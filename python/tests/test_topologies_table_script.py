"""scripts/topologies-table.py: the larger fixed topologies beside 5 active cameras."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "topologies-table.py"
FIELDS = ["method", "scene", "team", "cameras", "humans", "mpjpe_mm_mean", "mpjpe_mm_std"]


def write(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for row in rows:
            w.writerow(dict(zip(FIELDS, row)))


def test_each_topology_row_and_only_the_active_methods_of_the_5_camera_cell(tmp_path):
    topologies = tmp_path / "topologies.csv"
    scenes = tmp_path / "scenes.csv"
    write(topologies, [
        ("Fixed", "blank", "octagon8", 8, 6, 79.5, 5.7),
        ("Fixed+RANSAC", "blank", "octagon8", 8, 6, 45.7, 3.7),
        ("Fixed", "blank", "three_rings24", 24, 6, 54.7, 3.2),
    ])
    write(scenes, [
        ("Fixed", "blank", 5, 5, 6, 92.4, 6.0),
        ("Rule-based", "blank", 5, 5, 6, 70.3, 4.9),
        ("Ours (CTCR+WDL)", "blank", 5, 5, 6, 50.1, 3.0),
        ("Ours (CTCR+WDL)", "blank", 4, 4, 6, 60.0, 3.0),
        ("Ours (CTCR+WDL)", "wilderness", 5, 5, 6, 70.0, 3.0),
    ])
    out = subprocess.run([sys.executable, str(SCRIPT), str(topologies), str(scenes)],
                         capture_output=True, text=True, check=True).stdout
    assert "| octagon8 (fixed) | 8 | 79.5 ± 5.7 | 45.7 ± 3.7 | - | 78.5 |" in out
    assert "| three_rings24 (fixed) | 24 | 54.7 ± 3.2 | - | - | 87.0 |" in out
    assert "| Rule-based | 70.3 ± 4.9 | - |" in out
    assert "| Ours (CTCR+WDL) | 50.1 ± 3.0 | 51.6 |" in out
    # Passive cameras and other cells of the sweep stay out of the active rows.
    assert "92.4" not in out and "60.0" not in out and "70.0 ± 3.0" not in out


def test_a_sweep_without_the_cell_is_an_error(tmp_path):
    topologies = tmp_path / "topologies.csv"
    scenes = tmp_path / "scenes.csv"
    write(topologies, [("Fixed", "blank", "octagon8", 8, 6, 79.5, 5.7)])
    write(scenes, [("Rule-based", "wilderness", 5, 5, 6, 70.3, 4.9)])
    result = subprocess.run([sys.executable, str(SCRIPT), str(topologies), str(scenes)],
                            capture_output=True, text=True)
    assert result.returncode != 0 and "no Blank, 6-people rows" in result.stderr
