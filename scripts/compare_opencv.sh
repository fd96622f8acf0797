#!/bin/sh
# Compare our tracker with OpenCV's (see scripts/compare_opencv.py); the first run creates a
# virtual environment under target/opencv-venv and installs opencv-python-headless, numpy and
# matplotlib into it.
set -eu
cd "$(dirname "$0")/.."
exec python3 scripts/compare_opencv.py "$@"
