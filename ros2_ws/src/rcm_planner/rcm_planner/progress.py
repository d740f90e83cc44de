"""Progress of a long step (`rcm ports`): tqdm's bar on a terminal; in a pipe or a log, where a
bar's carriage returns run together, a plain line at every tenth and at the end."""

from __future__ import annotations

import sys

from tqdm import tqdm


class Progress:
    """`update(done)` with the count done so far of `total` `what`s; `close()` at the end."""

    def __init__(self, total: int, what: str, out=None):
        self.total, self.what, self.out = total, what, out or sys.stderr
        terminal = hasattr(self.out, "isatty") and self.out.isatty()
        self._bar = tqdm(total=total, desc=what, file=self.out) if terminal else None
        self._next_line = 0

    def update(self, done: int) -> None:
        if self._bar is not None:
            self._bar.update(done - self._bar.n)
        elif done >= self._next_line or done == self.total:
            print(f"{done} / {self.total} {self.what}", file=self.out, flush=True)
            self._next_line = done + max(1, self.total // 10)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
