"""What both Python queue tests need around the writer under test: driftd as a real process on
an external-source config, and the wait until its executor ticks.

The waiting uses tools/drift_shm.py's segment reader only; the writer each test exercises is
its own (drift_shm's writer, or docs_writer.py written from docs/queue.md alone).
"""
import os
import subprocess
import time


def external_config(source_dir, lease_timeout_s=None):
    """config/sim-trajectory.yaml with `policy.source: external` (and the lease timeout)."""
    with open(os.path.join(source_dir, "config", "sim-trajectory.yaml")) as f:
        text = f.read()
    text = text[: text.index("policy:")] + "policy:\n  source: external\n"
    if lease_timeout_s is not None:
        text = text.replace("queue:\n", f"queue:\n  writer_lease_timeout_s: {lease_timeout_s}\n", 1)
    return text


class Driftd:
    """driftd on `cfg` and shm `shm`, its output in `log_path`; killed by close() if still up."""

    def __init__(self, driftd, cfg, shm, log_path, extra_args=()):
        self.log = open(log_path, "w")
        self.proc = subprocess.Popen([driftd, "--config", cfg, "--shm-name", shm, *extra_args,
                                      "--no-status"],
                                     stdout=self.log, stderr=subprocess.STDOUT)

    def wait_for_segment(self, drift_shm, shm, tries=500, period_s=0.02):
        """The segment once the executor has ticked (current_step > 0), or None."""
        for _ in range(tries):
            try:
                seg = drift_shm.Segment(shm)
                if seg.current_step() > 0:
                    return seg
            except (FileNotFoundError, drift_shm.LayoutError):
                pass
            time.sleep(period_s)
        return None

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.log.close()
