"""scripts/table1.py: Table 1 over training seeds, with bootstrap intervals of differences."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "table1.py"
FIELDS = ["method", "team", "humans", "seed", "mpjpe_mm", "success_rate_200mm", "pck3d_150mm"]


def write_sweep(path, methods, teams=("3",)):
    """methods: name -> function (humans, episode) -> MPJPE, or (humans, episode, team) ->
    MPJPE when several teams are given."""
    with open(path / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for name, mpjpe in methods.items():
            for team in teams:
                for humans in (1, 2):
                    for episode in range(6):
                        value = mpjpe(humans, episode) if len(teams) == 1 else mpjpe(humans, episode, team)
                        w.writerow({"method": name, "team": team, "humans": humans, "seed": episode,
                                    "mpjpe_mm": value, "success_rate_200mm": 0.5, "pck3d_150mm": 0.5})


def run(path):
    out = subprocess.run([sys.executable, str(SCRIPT), str(path), "Ours", "--resamples", "400"],
                         capture_output=True, text=True, check=True)
    rows = {r["method"]: r for r in csv.DictReader(open(path / "table1.csv"))}
    return out.stdout, rows


def run_on_rows(path, fields, rows, args, table):
    """Writes `rows` (columns `fields`) as the sweep, runs the script against "Ours" with 100
    resamples and `args`, and returns the rows of the table file `table` by method."""
    with open(path / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    subprocess.run([sys.executable, str(SCRIPT), str(path), "Ours", "--resamples", "100", *args],
                   capture_output=True, text=True, check=True)
    return {r["method"]: r for r in csv.DictReader(open(path / table))}


def test_differences_to_ours_and_seed_means(tmp_path):
    methods = {}
    for seed in range(3):
        methods[f"Ours seed {seed}"] = lambda h, e, s=seed: 60.0 + 2 * s + h + (e % 3)
        methods[f"Copy seed {seed}"] = lambda h, e, s=seed: 60.0 + 2 * s + h + (e % 3)
        methods[f"MAPPO seed {seed}"] = lambda h, e, s=seed: 90.0 + 2 * s + h + (e % 3)
    methods["Fixed"] = lambda h, e: 150.0 + 10 * h
    write_sweep(tmp_path, methods)
    text, rows = run(tmp_path)
    # Seed s of ours: mean over counts (1, 2) of 60 + 2 s + h + 1 = 62.5 + 2 s; over seeds: 64.5.
    assert abs(float(rows["Ours"]["mpjpe_mm_mean"]) - 64.5) < 1e-9
    assert abs(float(rows["Ours"]["mpjpe_mm_seed_std"]) - 2.0) < 1e-9
    assert rows["Ours"]["seeds"] == "3" and rows["Fixed"]["seeds"] == "0"
    assert abs(float(rows["Fixed"]["mpjpe_mm_mean"]) - 165.0) < 1e-9
    # MAPPO is 30 mm worse in every episode: its interval holds 30 and not 0.
    lo, hi = float(rows["MAPPO"]["mpjpe_mm_diff_lo"]), float(rows["MAPPO"]["mpjpe_mm_diff_hi"])
    assert 0 < lo <= 30 <= hi
    # A copy of ours differs only by resampling: its interval holds 0.
    lo, hi = float(rows["Copy"]["mpjpe_mm_diff_lo"]), float(rows["Copy"]["mpjpe_mm_diff_hi"])
    assert lo < 0 < hi
    assert "| MAPPO | 3 | 36 |" in text
    # Seeded: the same files give the same table.
    again, _ = run(tmp_path)
    assert again == text


def test_an_unknown_reference_method_is_named(tmp_path):
    write_sweep(tmp_path, {"Fixed": lambda h, e: 100.0})
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "Ours"], capture_output=True, text=True)
    assert out.returncode != 0 and "no method `Ours`" in out.stderr and "Fixed" in out.stderr


def test_a_scene_keeps_its_episodes_only(tmp_path):
    rows = []
    for scene, offset in (("blank", 0.0), ("wilderness", 40.0)):
        for method, base in (("Ours", 60.0), ("Fixed", 100.0)):
            for humans in (1, 2):
                for episode in range(4):
                    rows.append({"method": method, "scene": scene, "humans": humans, "seed": episode,
                                 "mpjpe_mm": base + offset + humans, "success_rate_200mm": 0.5,
                                 "pck3d_150mm": 0.5})
    table = run_on_rows(tmp_path, ["method", "scene", *FIELDS[1:]], rows, ["--scene", "wilderness"],
                        "table1_wilderness.csv")
    assert abs(float(table["Ours"]["mpjpe_mm_mean"]) - 101.5) < 1e-9
    assert table["Ours"]["episodes"] == "8"
    assert (tmp_path / "table1_wilderness.md").read_text().startswith("Wilderness, mean over the people counts")
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "Ours", "--scene", "moon"],
                         capture_output=True, text=True)
    assert out.returncode != 0 and "no episode of scene `moon`" in out.stderr


def test_a_team_size_keeps_its_episodes_only(tmp_path):
    rows = []
    for cameras, offset in ((3, 0.0), (5, -20.0)):
        for method, base in (("Ours", 60.0), ("Fixed", 100.0)):
            for humans in (1, 2):
                for episode in range(4):
                    rows.append({"method": method, "scene": "blank", "cameras": cameras, "humans": humans,
                                 "seed": episode, "mpjpe_mm": base + offset + humans,
                                 "success_rate_200mm": 0.5, "pck3d_150mm": 0.5})
    table = run_on_rows(tmp_path, ["method", "scene", "cameras", *FIELDS[1:]], rows, ["--cameras", "5"],
                        "table1_5cams.csv")
    assert abs(float(table["Ours"]["mpjpe_mm_mean"]) - 41.5) < 1e-9
    assert abs(float(table["Fixed"]["mpjpe_mm_diff_lo"]) - 40.0) < 1e-9
    assert (tmp_path / "table1_5cams.md").read_text().startswith("Blank, 5 cameras, mean over")


def test_by_team_gives_each_method_and_team_its_own_row(tmp_path):
    # Fixed is 100 mm on the 8-camera formation and 50 mm on a 16-camera topology; ours flies
    # only 8 cameras (its rows on the topology would be another policy's).
    write_sweep(tmp_path, {
        "Fixed": lambda h, e, team: 100.0 if team == "8" else 50.0,
        "Ours": lambda h, e, team: 80.0 + (e % 2),
    }, teams=("8", "double_octagon16"))
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "Ours, 8 cameras", "--by-team",
                          "--resamples", "200"], capture_output=True, text=True, check=True)
    rows = {r["method"]: r for r in csv.DictReader(open(tmp_path / "table1_by_team.csv"))}
    assert set(rows) == {"Fixed, 8 cameras", "Fixed, double_octagon16", "Ours, 8 cameras",
                         "Ours, double_octagon16"}
    assert abs(float(rows["Fixed, 8 cameras"]["mpjpe_mm_mean"]) - 100.0) < 1e-9
    assert abs(float(rows["Fixed, double_octagon16"]["mpjpe_mm_mean"]) - 50.0) < 1e-9
    # The 16-camera topology is about 30.5 mm better than ours: its interval is negative.
    assert float(rows["Fixed, double_octagon16"]["mpjpe_mm_diff_hi"]) < 0
    assert "| Fixed, double_octagon16 | - | 12 |" in out.stdout
