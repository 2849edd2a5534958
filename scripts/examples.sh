#!/usr/bin/env bash
# Set everything up, then run graspkit's main job (the exact force-closure test) on every shipped
# grasp example, and each paper's analysis on its own example.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh yaml,mesh
for f in examples/wedge.yaml examples/pipe.yaml examples/quadrilateral.yaml examples/mesh_box.yaml; do
  echo "== graspkit closure $f"
  .venv/bin/graspkit closure "$f"
done
echo "== graspkit forces examples/quadrilateral.yaml        (paper 002)"
.venv/bin/graspkit forces examples/quadrilateral.yaml
echo "== graspkit regions examples/quadrilateral.yaml --edges 1,2,4 --at 2.016,6.191,1.300   (paper 000)"
.venv/bin/graspkit regions examples/quadrilateral.yaml --edges 1,2,4 --at 2.016,6.191,1.300
echo "== graspkit regions examples/regions_lshape.yaml --fingers 2 --mu 0.4"
.venv/bin/graspkit regions examples/regions_lshape.yaml --fingers 2 --mu 0.4
echo "== graspkit robustness examples/wedge.yaml --rho 4    (paper 003, Algorithm 1)"
.venv/bin/graspkit robustness examples/wedge.yaml --rho 4
echo "== graspkit robustness examples/wedge.yaml --rho-s --upper 4 --certify    (paper 003, Algorithm 2, structural direct method, certified bracket)"
.venv/bin/graspkit robustness examples/wedge.yaml --rho-s --upper 4 --certify
echo "== graspkit robustness examples/quadrilateral.yaml --rho-s    (paper 003's Algorithm 2 for a planar grasp on polygon edges: exact)"
.venv/bin/graspkit robustness examples/quadrilateral.yaml --rho-s
echo "== graspkit robustness examples/pipe.yaml --rho 3    (paper 003 Example 2, curved contact regions)"
.venv/bin/graspkit robustness examples/pipe.yaml --rho 3
echo "== graspkit robustness examples/pipe.yaml --rho-s    (paper 003 Example 2, Algorithm 2, direct method on curved regions)"
.venv/bin/graspkit robustness examples/pipe.yaml --rho-s
