"""Session 39 trial: tools/psnr_ceiling.py with unmeasured source pixels counted as free space in carving (not kept). Same arguments as psnr_ceiling."""
import sys
sys.path.insert(0, "tools")
import slotlifter_node.model.measured_depth as md
md._NOTHING_IN_FRONT = 1.0e4
import psnr_ceiling
psnr_ceiling.main()
