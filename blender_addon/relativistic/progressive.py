"""Progressive rendering: a frame's samples in rounds of consecutive sample ranges (the engine's
sample_offset), each round's image folded into a running mean. The rounds together are the
samples of one render of them all, so the mean equals that render within float rounding.

Used by the live F12 render (a partial image shown every second or so) and by the viewport
(a new image every fraction of a second). Holds no reference to Blender data: it may run on a
thread of its own, with the GIL released while the engine works."""
import time

import numpy as np


class Rounds:
    """Renders `total` samples of one frame, numbers `offset` .. `offset + total - 1` of each
    pixel's sequence, in rounds whose length aims at `round_seconds` of work each (None: every
    sample in one call); `on_round(mean_rgba, done)` is called after
    each round, `progress(fraction)` about every 20 ms while the engine works, the whole
    frame's fraction done: a true return stops the render at once, as with the bridge's own
    progress callback."""

    def __init__(self, bridge, camera, settings, total, round_seconds, offset=0):
        self.bridge = bridge
        self.camera = camera
        self.settings = settings
        self.total = total
        self.offset = offset
        self.round_seconds = round_seconds
        self.done = 0
        self.started = None
        self.stats = None
        self.cancelled = False
        self.seconds = 0.0  # wall time of the rounds so far
        self.state = None  # adaptive sampling's state, kept between the rounds

    def run(self, rgba, on_round=None, progress=None, passes=None, means=None):
        """Renders into rgba (the mean of every sample done); passes (a dict of the bridge's
        pass buffers) are filled by the first round, that is by the range's first sample as
        the single render fills them; means (another such dict) hold means over every sample
        done, as rgba does. Returns the last round's stats."""
        means = means or {}
        one_call = self.round_seconds is None or self.total == 1
        # Adaptive sampling: every round continues the buffers themselves, with the state the
        # engine keeps in them (which pixels still sample, and their noise estimate's data).
        adaptive = self.settings.get("adaptive_threshold", 0.0) > 0.0
        self.state = np.zeros(rgba.size, np.float32) if adaptive else None
        extra = {"adaptive_state": self.state} if adaptive else {}
        # Rendered into the buffers themselves (one call, or continued by the engine), or by
        # pieces folded into running sums here.
        in_place = one_call or adaptive
        # The colour and each mean pass: the buffer to fill, the round's piece, its sum.
        folds = [(rgba, *self._fold(rgba, in_place))] + \
            [(buf, *self._fold(buf, in_place)) for buf in means.values()]
        pieces = {key: fold[1] for key, fold in zip(means, folds[1:])}
        piece = folds[0][1]
        self.started = time.perf_counter()
        seconds_per_sample = None
        while self.done < self.total:
            remaining = self.total - self.done
            if one_call:
                count = remaining
            elif seconds_per_sample is None:
                count = 1
            else:
                count = int(self.round_seconds / max(seconds_per_sample, 1e-9))
                # Grow at most fourfold: the first rounds' timing is rough.
                count = max(1, min(count, 4 * self.done, remaining))
            settings = dict(self.settings, samples=count, sample_offset=self.offset + self.done)
            base = self.done

            def report(fraction, base=base, count=count):
                return bool(progress and progress((base + fraction * count) / self.total))

            t0 = time.perf_counter()
            stats = self.bridge.render(self.camera, settings, piece, progress=report,
                                       **(passes if passes and base == 0 else {}), **pieces,
                                       **extra)
            self.seconds = time.perf_counter() - self.started
            if stats["cancelled"]:
                self.cancelled = True
                self.stats = stats
                return stats
            seconds_per_sample = (time.perf_counter() - t0) / count
            self.done += count
            self.stats = stats
            if not in_place:
                for target, part, total_sum in folds:
                    total_sum += part.astype(np.float64) * count
                    np.divide(total_sum, self.done, out=target, casting='same_kind')
            if on_round is not None:
                on_round(rgba, self.done)
        return self.stats

    @staticmethod
    def _fold(buf, in_place):
        """A round's piece of a buffer and the running sum it folds into (rendered in place:
        the buffer itself, and no sum)."""
        if in_place:
            return buf, None
        return np.empty(buf.size, np.float32), np.zeros(buf.size, np.float64)

    def sample_counts(self, pixels):
        """The samples each pixel took (float32, one per pixel)."""
        if self.state is None:
            return np.full(pixels, float(self.done), np.float32)
        return np.abs(self.state[0::4])

    def mean_samples(self):
        """With adaptive sampling, the samples per pixel the rounds so far took on average
        (None without it)."""
        if self.state is None or not self.done:
            return None
        return float(self.sample_counts(self.state.size // 4).mean())

    def remaining_seconds(self):
        """A forecast of the time left, from the time per sample so far; with adaptive
        sampling, per sample of a pixel, for the pixels still sampling."""
        if not self.done or self.started is None:
            return None
        elapsed = time.perf_counter() - self.started
        if self.state is None:
            return elapsed / self.done * (self.total - self.done)
        taken = float(self.sample_counts(self.state.size // 4).sum())
        going = int(np.count_nonzero(self.state[0::4] > 0))
        return elapsed / max(taken, 1.0) * going * (self.total - self.done)


def clock(seconds):
    """Seconds as Blender's stats show times: MM:SS.ss (H:MM:SS.ss past an hour)."""
    if seconds is None:
        return "--:--"
    minutes, s = divmod(max(seconds, 0.0), 60.0)
    hours, minutes = divmod(int(minutes), 60)
    if hours:
        return f"{hours}:{minutes:02d}:{s:05.2f}"
    return f"{minutes:02d}:{s:05.2f}"
