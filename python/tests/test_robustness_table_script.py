"""scripts/robustness-table.py: accuracy and safety per setting, changes against the first."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "robustness-table.py"


def write_sweep(path, episodes, near_counts):
    """episodes: (method, humans, mpjpe, success, closest); near_counts: method -> (near, far)."""
    path.mkdir()
    with open(path / "episodes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "humans", "mpjpe_mm", "success_rate_200mm", "min_camera_human_distance_m"])
        w.writerows(episodes)
    with open(path / "histograms.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "team", "metric", "bin_low", "bin_high", "count"])
        for method, (near, far) in near_counts.items():
            w.writerow([method, 3, "min_camera_human_distance_m", 0.25, 0.5, near])
            w.writerow([method, 3, "min_camera_human_distance_m", 0.5, 0.75, far])
            w.writerow([method, 3, "pitch_deg", -90, 0, 999])


def test_seeds_pool_and_changes_are_against_the_first_setting(tmp_path):
    write_sweep(tmp_path / "plain", [
        ("Ours seed 0", 1, 60.0, 0.9, 0.2), ("Ours seed 1", 1, 64.0, 0.8, 0.1),
        ("Ours seed 0", 2, 70.0, 0.9, 0.3), ("Ours seed 1", 2, 74.0, 0.8, 0.4),
        ("Rule-based", 1, 80.0, 0.7, 0.9), ("Rule-based", 2, 80.0, 0.7, 0.7),
    ], {"Ours seed 0": (3, 7), "Ours seed 1": (1, 9), "Rule-based": (0, 10)})
    write_sweep(tmp_path / "oca", [
        ("Ours seed 0", 1, 61.0, 0.9, 0.5), ("Ours seed 0", 2, 71.0, 0.9, 0.6),
        ("Rule-based", 1, 79.0, 0.7, 1.0), ("Rule-based", 2, 79.0, 0.7, 0.8),
    ], {"Ours seed 0": (1, 9), "Rule-based": (0, 10)})
    out = subprocess.run([sys.executable, str(SCRIPT), f"plain={tmp_path / 'plain'}", f"oca={tmp_path / 'oca'}"],
                         capture_output=True, text=True, check=True).stdout
    # Ours over both seeds: counts 1 and 2 average 62 and 72, so 67.0; 4 of 20 steps near.
    assert "| plain | Ours | 67.0 | +0.0 | 0.850 | 0.25 | 0.10 | 4 (20.0 %) |" in out
    assert "| oca | Ours | 66.0 | -1.0 | 0.900 | 0.55 | 0.50 | 1 (10.0 %) |" in out
    assert "| oca | Rule-based | 79.0 | -1.0 | 0.700 | 0.90 | 0.80 | 0 (0.0 %) |" in out


def test_arguments_must_name_their_setting(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)
    assert result.returncode != 0 and "NAME=EVAL_DIR" in result.stderr
