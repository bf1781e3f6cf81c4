#!/bin/sh
# MIT CSAIL (Freiburg SLAM benchmark) through `relock import --carmen` and
# MRPT's rbpf-slam (package mrpt-apps), headless, with one of the example
# configs MRPT ships; then scored with the relations metric by
# relock_slam_bench beside odometry and relock map. docs/BENCHMARKS.md.
#
#   bench/rbpf_mit_csail.sh BUILD_DIR OUT_DIR [CONFIG.ini] [-- relock import options ...]
#
# CONFIG defaults to MRPT's gridmapping_optimal_sampling.ini; only its
# rawlog and output paths and its display/logging switches are changed.
set -eu
build=$(cd "$1" && pwd)
out=$2
shift 2
config=/usr/share/mrpt/config_files/rbpf-slam/gridmapping_optimal_sampling.ini
if [ $# -gt 0 ] && [ "$1" != "--" ]; then config=$1; shift; fi
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
data=$(cd "$(dirname "$0")/../../shared/data/slam-benchmark-2d" 2>/dev/null && pwd || echo /work/shared/data/slam-benchmark-2d)
command -v rbpf-slam >/dev/null || { echo "error: rbpf-slam not found (Debian package mrpt-apps)"; exit 1; }
mkdir -p "$out"
out=$(cd "$out" && pwd)

"$build/relock" import --carmen "$data/original/mit-csail.clf" --actions-observations --out "$out/mit.rawlog" "$@"
"$build/relock" info "$out/mit.rawlog" | sed -n '/import note/,$p'

# Headless: no window, no 3D scenes or map images, no keyboard.
sed -e "s|^rawlog_file *=.*|rawlog_file=$out/mit.rawlog|" \
    -e "s|^logOutput_dir *=.*|logOutput_dir=$out/rbpf|" \
    -e "s|^SHOW_PROGRESS_IN_WINDOW *=.*|SHOW_PROGRESS_IN_WINDOW=0|" \
    -e "s|^SAVE_3D_SCENE *=.*|SAVE_3D_SCENE=0|" \
    -e "s|^SAVE_MAP_IMAGES *=.*|SAVE_MAP_IMAGES=0|" \
    -e "s|^LOG_FREQUENCY *=.*|LOG_FREQUENCY=0|" \
    -e "s|^verbosity_level *=.*|verbosity_level=WARN|" \
    "$config" > "$out/rbpf.ini"
start=$(date +%s)
rbpf-slam "$out/rbpf.ini" "$out/mit.rawlog" < /dev/null > "$out/rbpf.log" 2>&1
echo "rbpf-slam: $(( $(date +%s) - start )) s"
# log_estimated_path.txt: step x y z yaw pitch roll t (the filter's mean at each step) -> TUM.
awk '{ printf "%.6f %.6f %.6f 0 0 0 %.9f %.9f\n", $8, $2, $3, sin($5 / 2), cos($5 / 2) }' \
    "$out/rbpf/log_estimated_path.txt" > "$out/rbpf.tum"
"$build/relock_slam_bench" "$data" "rbpf-slam ($(basename "$config" .ini))=$out/rbpf.tum"
