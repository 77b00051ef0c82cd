#!/usr/bin/env bash
# The main job, end to end, on a fresh Debian 12 machine (the README's first command):
# installs the packages, builds, starts evod with its defaults in the background, submits the
# quadruped's walking recipe for 120 generations (about five minutes on 2 cores), watches it to
# the end, downloads the champion, replays it (its gait report and walking check, and its
# trajectory) and stops evod. A generation budget, not a time limit, so that every machine ends
# with the same champion: docs/champions/quadruped-walk.champion.json.
#   deploy/quickstart.sh [PRESET [GENERATIONS]]   (default quadruped-walk 120; evoctl submit --help lists presets)
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-quadruped-walk}
generations=${2:-120}

deploy/install-deps.sh
cmake -S . -B build -G Ninja
cmake --build build

# evod with its defaults (127.0.0.1:7433, state in ~/.local/state/evod); its log goes to evod.log
build/bin/evod 2>evod.log >evod.out &
evod=$!
trap 'kill -TERM $evod 2>/dev/null; wait $evod 2>/dev/null || true' EXIT
for _ in $(seq 100); do grep -q 'listening on' evod.out 2>/dev/null && break; sleep 0.1; done
grep -q 'listening on' evod.out || { echo "quickstart: evod did not start; see evod.log" >&2; exit 1; }

id=$(build/bin/evoctl submit -q --preset "$preset" --generations "$generations")
echo "quickstart: submitted $id ($preset); watching it"
build/bin/evoctl watch "$id"
build/bin/evoctl champion "$id" -o "$preset.champion.json"
build/bin/evoctl replay "$preset.champion.json" --trajectory "$preset.trajectory.csv"
echo "quickstart: champion in $preset.champion.json, its trajectory in $preset.trajectory.csv; evod log in evod.log"
