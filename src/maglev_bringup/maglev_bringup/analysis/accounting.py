"""Message accounting: which samples of each topic a recorder holds, against what the nodes published.

A lockstep run publishes every sample topic once per control sample (``/clock``
once every ``clock_every`` samples), numbered by the message's ``sample`` field
(``/clock`` by its stamp).  A :class:`TopicLedger` keeps the sample numbers a
recorder received on one topic, tells how far they are contiguous (the flow
control of ``maglev_msgs/RecordProgress``) and which repeats it dropped; :func:`audit`
compares the ledgers with the end of the run and with the nodes' own counts
(``published <topic>`` on /diagnostics, :mod:`maglev_common.node`) and names every
shortfall, duplicate and gap.  A record is complete, or the run is a failure.

The sample number is read from the serialised message without deserialising it:
every sample message of this workspace starts with a ``std_msgs/Header`` followed by
``uint64 sample`` (:func:`cdr_sample`).
"""

import bisect
import math
import struct

_ENDIAN = {b'\x00\x00': '>', b'\x00\x01': '<', b'\x00\x02': '>', b'\x00\x03': '<'}


def _endian(data):
    try:
        return _ENDIAN[bytes(data[:2])]
    except KeyError:
        raise ValueError(f'not a CDR message (encapsulation {bytes(data[:2])!r})') from None


def cdr_sample(data):
    """``sample`` of a serialised message ``std_msgs/Header header; uint64 sample; ...``."""
    order = _endian(data)
    (length,) = struct.unpack_from(order + 'I', data, 12)    # frame_id, after stamp (sec, nanosec)
    offset = 16 + length
    offset += -(offset - 4) % 8                              # uint64 alignment from the CDR body start
    return struct.unpack_from(order + 'Q', data, offset)[0]


def cdr_clock_ns(data):
    """Time in ns of a serialised ``rosgraph_msgs/Clock``."""
    sec, nanosec = struct.unpack_from(_endian(data) + 'iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def stamp_sample(stamp_ns, rate_hz):
    """Control sample stamped ``stamp_ns`` at ``rate_hz`` (the inverse of the plant's stamps)."""
    return round(stamp_ns * rate_hz / 1e9)


def clock_sample(data, rate_hz):
    """Control sample of a serialised /clock message at ``rate_hz``."""
    return stamp_sample(cdr_clock_ns(data), rate_hz)


class TopicLedger:
    """The sample numbers held of one topic, as ranges (a run of any length costs a few entries).

    Parameters
    ----------
    topic : str
    every : int
        The topic carries samples ``0, every, 2 every, ...`` (1: every sample).

    The samples on the topic's period are kept as sorted, disjoint ranges of their index
    ``k // every`` (``[first, last]``); samples off the period (which a run should not have) in a set.
    """

    def __init__(self, topic, every=1):
        self.topic = topic
        self.every = every
        self.count = 0            # distinct samples held
        self.repeats = 0
        self._ranges = []
        self._off_period = set()

    def add(self, sample):
        """Hold ``sample``; False if it was already held (a repeat, to drop)."""
        if sample % self.every:
            if sample in self._off_period:
                self.repeats += 1
                return False
            self._off_period.add(sample)
            self.count += 1
            return True
        i, ranges = sample // self.every, self._ranges
        j = len(ranges) - 1
        if j >= 0 and ranges[j][0] > i:           # (in order, the common case, skips the search)
            j = bisect.bisect_right(ranges, [i, math.inf]) - 1
        if j >= 0 and ranges[j][1] >= i:
            self.repeats += 1
            return False
        self.count += 1
        joins_left = j >= 0 and ranges[j][1] == i - 1
        joins_right = j + 1 < len(ranges) and ranges[j + 1][0] == i + 1
        if joins_left and joins_right:
            ranges[j][1] = ranges[j + 1][1]
            del ranges[j + 1]
        elif joins_left:
            ranges[j][1] = i
        elif joins_right:
            ranges[j + 1][0] = i
        else:
            ranges.insert(j + 1, [i, i])
        return True

    @property
    def complete_through(self):
        """Highest control sample ``k`` such that every sample of this topic up to ``k`` is held (-1: none)."""
        if not self._ranges or self._ranges[0][0] != 0:
            return -1
        return (self._ranges[0][1] + 1) * self.every - 1

    @property
    def last_held(self):
        """The highest sample held (-1: none)."""
        on_period = self._ranges[-1][1] * self.every if self._ranges else -1
        return max([on_period, *self._off_period])

    def missing(self, last):
        """Ranges ``(first, last)`` of the samples up to ``last`` not held."""
        if last < 0:
            return []
        end, cursor, gaps = last // self.every, 0, []
        for first, final in self._ranges:
            if first > end:
                break
            if first > cursor:
                gaps.append((cursor, first - 1))
            cursor = max(cursor, final + 1)
        if cursor <= end:
            gaps.append((cursor, end))
        return [(a * self.every, b * self.every) for a, b in gaps]

    def unexpected(self, last):
        """Samples held that the run should not have (past ``last``, or off the topic's period)."""
        beyond = [i * self.every for first, final in self._ranges
                  for i in range(max(first, last // self.every + 1 if last >= 0 else 0), final + 1)
                  if i * self.every > last]
        return sorted(beyond + list(self._off_period))


def _ranges_text(ranges, limit=4):
    parts = [f'{a}' if a == b else f'{a}-{b}' for a, b in ranges[:limit]]
    if len(ranges) > limit:
        parts.append(f'... ({len(ranges)} ranges)')
    return ', '.join(parts)


def audit(ledgers, last, published=None, continuity=True):
    """``(messages, problems)`` of a run whose last sample is ``last``.

    Parameters
    ----------
    ledgers : iterable of TopicLedger
    last : int
        The run's last control sample (-1: none).
    published : dict, optional
        ``{topic: (published, republished)}`` summed over the nodes' final counts;
        a topic missing from it (a node that never reported) is a problem.
    continuity : bool
        Every sample ``0..last`` is expected (lockstep); without it (the wall clock,
        whose ticks a device may skip) only the counts are compared.

    Returns
    -------
    messages : dict
        ``{topic: {'published', 'republished', 'recorded', 'repeats_dropped'}}`` (None where unknown).
    problems : list of str
        Each names the topic and what is wrong; empty for a complete record.
    """
    messages, problems = {}, []
    for ledger in ledgers:
        topic = ledger.topic
        gaps = ledger.missing(last) if continuity else []
        if gaps:
            problems.append(f'{topic}: samples {_ranges_text(gaps)} missing')
        extra = ledger.unexpected(last) if continuity else []
        if extra:
            problems.append(f'{topic}: samples {_ranges_text([(k, k) for k in extra])} unexpected '
                            f'(the run ends at sample {last})')
        messages[topic], problem = _counted(topic, ledger.count, ledger.repeats, published,
                                            'duplicate publications' if continuity and not gaps else 'not recorded')
        problems += problem
    return messages, problems


def audit_counts(recorded, published):
    """``(messages, problems)`` as :func:`audit` without continuity, from a recorder's own counts.

    Parameters
    ----------
    recorded : dict
        ``{topic: (recorded, repeats_dropped)}`` as a recorder in another process reports them
        (:mod:`maglev_bringup.nodes.graph_recorder_node`).
    published : dict
        ``{topic: (published, republished)}`` summed over the nodes' final counts.
    """
    messages, problems = {}, []
    for topic, (count, repeats) in recorded.items():
        messages[topic], problem = _counted(topic, count, repeats, published, 'not recorded')
        problems += problem
    return messages, problems


def _counted(topic, count, repeats, published, shortfall):
    """The ``messages`` entry of ``topic`` and its problems (a list) against the nodes' counts;
    ``shortfall`` names a count below the published one."""
    sent, resent = (published or {}).get(topic, (None, None))
    entry = {'published': sent, 'republished': resent, 'recorded': count, 'repeats_dropped': repeats}
    if published is None:
        return entry, []
    if sent is None:
        return entry, [f'{topic}: no publisher reported its count']
    if sent > count:
        return entry, [f'{topic}: {sent} published, {count} recorded ({shortfall})']
    if sent < count:
        return entry, [f'{topic}: {sent} published but {count} recorded']
    return entry, []


def clock_period_samples(plan):
    """Samples between two /clock messages of a plan's plant (its ``clock_period_s``; at least 1)."""
    rate = plan.control_rate_hz
    return max(1, round(plan.nodes[0].parameters.get('clock_period_s', 1.0 / rate) * rate))
