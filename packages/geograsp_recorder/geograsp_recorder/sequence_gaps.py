"""Message drops from publication sequence numbers.

The middleware numbers each writer's messages 1, 2, ...

Per topic with a single writer: a gap between consecutive numbers is a drop; a first number above 1
counts messages sent before the reader matched; a number below the previous one is a restarted
writer (counting goes on from its number). Topics marked as having several writers are not checked
(numbers interleave).
"""

from __future__ import annotations


class SequenceGaps:
    def __init__(self) -> None:
        self.last: dict[str, int] = {}
        self.dropped: dict[str, int] = {}
        self.before_first: dict[str, int] = {}
        self.unchecked: set[str] = set()

    def mark_several_writers(self, topic: str) -> None:
        """Stop checking ``topic``: several writers interleave their numbers.

        What it counted before the second writer was known (their numbers already interleaved,
        as two composed nodes' /parameter_events do from the start) is dropped with it.
        """
        self.unchecked.add(topic)
        for counts in (self.dropped, self.before_first):
            counts.pop(topic, None)

    def see(self, topic: str, number: int | None) -> None:
        """Account one received message's publication sequence number (None: not provided)."""
        if number is None or topic in self.unchecked:
            return
        last = self.last.get(topic)
        if last is None:
            if number > 1:
                self.before_first[topic] = self.before_first.get(topic, 0) + number - 1
        elif number > last + 1:
            self.dropped[topic] = self.dropped.get(topic, 0) + number - last - 1
        self.last[topic] = number

    def report(self) -> dict:
        return {
            "dropped": dict(sorted(self.dropped.items())),
            "sent_before_recording": dict(sorted(self.before_first.items())),
            "not_checkable": sorted(self.unchecked),
        }
