"""Shared helpers of the plotting scripts in this folder."""
import os
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path):
    """Write a figure atomically: a temporary file beside the target, then rename, so an
    interrupted run never leaves half a PNG."""
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=os.path.dirname(path) or ".")
    os.close(fd)
    fig.savefig(tmp, dpi=130, bbox_inches="tight")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    plt.close(fig)
