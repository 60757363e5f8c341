#!/usr/bin/env bash
# ParaView files read back by VTK itself: short cycling runs of the three
# models with a trajectory, `tissue export --vtk`, and tests/vtk/check.py. Installs the
# `vtk` wheel from PyPI when it is missing.
# usage: tests/vtk/check.sh path/to/tissue
set -euo pipefail
bin=$(realpath "$1")
here=$(dirname "$(realpath "$0")")
python3 -c "import numpy" 2>/dev/null || python3 -m pip install --quiet numpy
python3 -c "import vtkmodules.vtkIOXML" 2>/dev/null || python3 -m pip install --quiet vtk
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for kind in avm spv tvm; do
    drive="--set model.v0=0.05"
    [ "$kind" = tvm ] && drive="--set model.v0=0 --set model.temperature=4.5e-4"
    # shellcheck disable=SC2086
    "$bin" run --out "$work/$kind" --set model.kind=$kind $drive \
        --set cycling.tau_delta=30 --set run.duration=20 --set trajectory.every=2 \
        --set observe.dynamics.max_lag=10 --set run.max_move=0.01 > /dev/null
    "$bin" export "$work/$kind" --vtk --out "$work/$kind-vtk" > /dev/null
    python3 "$here/check.py" "$work/$kind" "$work/$kind-vtk" | sed "s/^/$kind /"
done
