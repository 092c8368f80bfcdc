#!/usr/bin/python3
"""scripts/render_states.py on a real test's micro/ folder (the one python.figure2_example wrote): the
pictures of each state exist and are not blank (many distinct colours, not one background).
Usage: check_render.py SOURCE_DIR MICRO_DIR OUT_DIR"""

import subprocess
import sys

import matplotlib.image
import numpy

source, micro, out = sys.argv[1:4]
subprocess.run([sys.executable, source + "/scripts/render_states.py", micro, "--states", "O,E", "--out", out],
               check=True)
for name in ("beads_O", "beads_E", "network_O", "network_E"):
    image = matplotlib.image.imread("%s/%s.png" % (out, name))
    colours = len(numpy.unique(image.reshape(-1, image.shape[-1])[:, :3], axis=0))
    drawn = numpy.mean(numpy.any(image[:, :, :3] < 0.95, axis=2))  # not the white background
    assert colours > 200 and drawn > 0.1, (name, colours, drawn)
    print("%s: %d colours, %.0f %% drawn" % (name, colours, 100 * drawn))
