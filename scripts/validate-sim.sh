#!/usr/bin/env bash
# Regenerates docs/simulator-validation.md: runs `activepose simulate` over the settings that
# show the phenomena the paper relies on, and writes the numbers into the report.
# Usage: scripts/validate-sim.sh [EPISODES] [STEPS]   (defaults 20 episodes of 500 steps, seed 0;
#        ACTIVEPOSE_BIN=PATH to run a given CLI binary instead of building one)
set -euo pipefail
cd "$(dirname "$0")/.."
episodes="${1:-20}"
steps="${2:-500}"
# ACTIVEPOSE_BIN: an already built CLI to use instead (e.g. a copy that no concurrent build in the
# same target directory can replace while the runs go on); otherwise the one cargo builds here
# (honours CARGO_TARGET_DIR, as cargo does).
source scripts/lib/activepose-bin.sh
out=docs/simulator-validation.md

# One table row from two runs of the same settings, with the detector of crowd_pose_v2
# (before: issue 12's fit) and the default one (after: issue 18's refit): the settings and the
# metrics.
row() {
  local label="$1"; shift
  local run=("$bin" simulate --episodes "$episodes" --steps "$steps" --seed "${seed:-0}" --json "$@")
  python3 -c '
import json, sys
label, before, after = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
keys = ["mpjpe_mm", "success_rate_200mm", "pck3d_150mm", "lost_joint_ratio"]
cells = [f"{before[k]:{f}} | {after[k]:{f}}" for k, f in zip(keys, [".1f", ".3f", ".3f", ".3f"])]
print("| %s | %s |" % (label, " | ".join(cells)))
' "$label" "$("${run[@]}" --detector-model crowd-pose-v2)" "$("${run[@]}")"
}

header() {
  echo "| $1 | MPJPE (mm) before | after | success (200 mm) before | after | PCK3D (150 mm) before | after | lost joints before | after |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
}

{
  echo "# Simulator validation"
  echo
  echo "Made by \`scripts/validate-sim.sh $episodes $steps\`: every row is"
  echo "\`activepose simulate --episodes $episodes --steps $steps --seed 0\` with the settings shown, on"
  echo "$(date -u +%Y-%m-%d). MPJPE is the mean per-frame error of the target over its reconstructed joints"
  echo "(lost joints left out, their share in the last column; see docs/metrics.md). Fixed cameras never"
  echo "move or turn. Absolute numbers are this simulator's, not Unreal Engine's; what must hold is the"
  echo "direction of each comparison. Each figure is shown *before* and *after* issue 18: the same run with"
  echo "\`--detector-model crowd-pose-v2\` (issue 12's detector model, of crowd_pose_v2) and with the default"
  echo "detector of crowd_pose_v3, refitted to the corrected evidence: a heavy tail of confident wrong"
  echo "guesses for visible joints with a narrower Gaussian core, and a shallower miss curve by person"
  echo "height (docs/detector-model.md). Both columns run in today's world (crowd_pose_v4: joints no person"
  echo "could have are lost), and \`simulate\` runs its episodes through the environment, as \`eval\` does, so"
  echo "an episode here is the one \`eval\` scores for the same seed."
  echo
  echo "## More fixed cameras, lower error (Blank, 6 people)"
  echo
  header "cameras"
  for c in 2 3 4 5; do row "$c" --scene blank --cams "$c" --humans 6; done
  echo
  echo "## More people, more occlusion, higher error (Blank, 3 and 4 fixed cameras)"
  echo
  echo "MPJPE leaves lost joints out. Three fixed cameras often see a joint from only two views, and"
  echo "when one of the two is fooled (a confident guess on an occluder) the joint can land far off."
  echo "Before crowd_pose_v4 such joints, metres away from where any person could stand, made the"
  echo "3-camera MPJPE heavy-tailed and seed-dependent (this report as of commit f07a9db shows it at"
  echo "7 people); they are lost now, which the lost-joint share counts, and the MPJPE"
  echo "is steady across seeds (next table). Four cameras seldom lose the target, and their MPJPE shows"
  echo "the error that occlusion adds."
  echo
  header "people, 3 cameras"
  for h in 1 3 5 7; do row "$h" --scene blank --cams 3 --humans "$h"; done
  echo
  header "people, 4 cameras"
  for h in 1 3 5 7; do row "$h" --scene blank --cams 4 --humans "$h"; done
  echo
  echo "The same 3-camera runs from other seeds (\`--seed\` 100 and 200 instead of 0):"
  echo
  header "people, 3 cameras, seed"
  for h in 5 7; do
    for s in 100 200; do seed=$s row "$h, seed $s" --scene blank --cams 3 --humans "$h"; done
  done
  echo
  echo "## Cameras closer to the person see a smaller error (Blank, the target alone, 4 fixed cameras)"
  echo
  echo "The square formation's distance from the centre scaled (cameras re-aimed at the centre, 3 m"
  echo "high): 1.0 is the corners (+-5, +-5), about 7 m from the centre. The error falls as the"
  echo "cameras come closer until, at the smallest scale, the target walking the whole 10 x 10 m area"
  echo "leaves their views (lost joints) and is seen from steep angles; the per-camera effect is pinned"
  echo "by the test perception::tests::error_grows_with_distance_and_tiny_people_are_missed."
  echo
  header "formation scale"
  for f in 1.0 0.85 0.7 0.45; do row "$f" --scene blank --cams 4 --humans 1 --formation-scale "$f"; done
  echo
  echo "## RANSAC beats plain DLT when people occlude each other (Blank, 6 people)"
  echo
  header "triangulation"
  for c in 3 5; do
    row "$c cameras, DLT" --scene blank --cams "$c" --humans 6
    row "$c cameras, RANSAC" --scene blank --cams "$c" --humans 6 --ransac
  done
  echo
  echo "## The unseen scenes are harder than Blank (4 fixed cameras, 6 people)"
  echo
  header "scene"
  for s in blank school_gym urban_street wilderness; do row "$s" --scene "$s" --cams 4 --humans 6; done
  echo
  echo "## What was changed in the simulator to make these appear"
  echo
  echo "- The pixel floor of the noise (\`pixel_floor_px\`, sigma0 in docs/paper.md): with noise proportional to the"
  echo "  box alone the 3D error does not grow with distance, and moving closer would not help."
  echo "- ReID mislabels only people who overlap in the image (commit f37bb09), as a ReID network"
  echo "  confuses people who stand together; random swaps between people far apart gave the team"
  echo "  errors that had nothing to do with occlusion."
  echo "- A detector reports nothing outside its image (commit 30aec2f): guesses for out-of-frame joints"
  echo "  were outliers that no camera move could avoid."
  echo "- Confident guesses for a joint another person hides land, half the time, on that person's same"
  echo "  joint (\`occluder_outlier_share\`, the starting model's \"on the occluder\" in docs/paper.md). With displaced points alone"
  echo "  the 3-camera MPJPE fell from 5 to 7 people (this report as of commit a3dbe54) while the"
  echo "  lost-joint share rose: a bigger crowd hid joints without corrupting them."
  echo "- Issue 12 (crowd_pose_v2, the *before* columns): the detector's relative noise, confident outliers for"
  echo "  joints in plain view, confidence and the person detector's misses depend on the box height."
  echo "- Issue 18 (crowd_pose_v3, the *after* columns), refitted to the corrected evidence of"
  echo "  docs/detector-model.md: 7 % of visible joints are confident wrong guesses at any size (MPII's tail),"
  echo "  the Gaussian core halves (\`noise_scale\` 0.21 to 0.10, fitted on calibrate's clean views), and the"
  echo "  miss curve follows CityPersons (half of the people missed at 20 px instead of 26, slope 1.5 instead"
  echo "  of 3: fewer misses of the smallest people, more of the medium and large ones)."
  echo
  echo "## The detector model per band of person height (\`activepose calibrate --seed 0\`)"
  echo
  echo "One person alone, nobody else, cameras at 1.5 m height all around at 1.6 to 14 m; bands of the true"
  echo "box height. Keypoint AP uses COCO's OKS with the segment area (taken as 0.53 of the box area,"
  echo "CrowdPose's convention) and counts the detected views; the miss rate is the share of views without a"
  echo "detection; the median error is over visible joints reported with confidence above 0.3; the ReID error"
  echo "is the share of the same views, with a second person 0.5 m beside the first and both detected with"
  echo "overlapping boxes, in which the first carries the wrong identity (no published range exists)."
  echo "*Before*: \`--detector-model crowd-pose-v2\`; *after*: the default. The published ranges and their"
  echo "sources are in docs/detector-model.md."
  echo
  echo "| box height (px) | views | keypoint AP before | after | published | miss rate before | after | published | median error (px) before | after | visible confidence before | after | ReID views before | after | ReID error before | after | published |"
  echo "|---|---:|---:|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"
  python3 -c '
import json, sys
before, after = json.loads(sys.argv[1]), json.loads(sys.argv[2])
for b, a in zip(before, after):
    band = a["band"]
    ap, miss, reid = band["published_keypoint_ap"], band["published_miss_rate"], band["published_reid_error_rate"]
    print("| %s | %d | %.3f | %.3f | %.2f-%.2f | %.3f | %.3f | %.2f-%.2f | %.2f | %.2f | %.2f | %.2f | %d | %d | %.3f | %.3f | %s |" % (
        band["label"], a["views"], b["keypoint_ap"], a["keypoint_ap"], ap[0], ap[1],
        b["miss_rate"], a["miss_rate"], miss[0], miss[1], b["median_error_px"], a["median_error_px"],
        b["mean_visible_confidence"], a["mean_visible_confidence"], b["reid_views"], a["reid_views"],
        b["reid_error_rate"], a["reid_error_rate"], "none" if reid is None else "%.2f-%.2f" % tuple(reid)))
' "$("$bin" calibrate --seed 0 --detector-model crowd-pose-v2)" "$("$bin" calibrate --seed 0)"
} > "$out.partial"
mv "$out.partial" "$out"
echo "wrote $out" >&2
