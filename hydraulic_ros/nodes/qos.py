"""The QoS profiles of the node graph, and why each is what it is.

Rule for every topic a user may publish to from the command line (setpoint,
setpoint trajectory, e-stop, e-stop reset): the *subscription* is reliable and
volatile. ``ros2 topic pub`` and a plain rclpy publisher (``create_publisher(T,
topic, 10)``) offer reliable + volatile; DDS matches a subscription only if the
publisher offers at least what it requests, so a transient-local subscription
never hears them (the controller once logged "offering incompatible QoS ...
DURABILITY" and dropped every README setpoint). A reliable volatile
subscription matches volatile and transient-local publishers alike.

A volatile subscription does not receive what a transient-local publisher sent
before the two were matched (both ways: a publisher that publishes the moment
*it* sees the subscription can be ahead of the subscriber's side of discovery;
measured in the lockstep graph: 2 of 3 first samples lost). For those,
:class:`LatchedInput` adds, for each transient-local publisher that appears
(``setpoint step``, ``setpoint sine``, ``ros2 topic pub --qos-durability
transient_local``), a transient-local subscription that takes its last sample
and is then removed; this is also how a controller that starts late gets the
last setpoint. Default-QoS publishers meet only the volatile subscription
(only during the moments a transient-local one exists would ``ros2 topic pub``
see an incompatible subscription: one warning, delivery unaffected).

::

    | profile | reliability | durability | depth | used for |
    |---|---|---|---|---|
    | :data:`STREAM_QOS` | reliable | volatile | 10000 | publishers of the sensor streams and the controller diagnostics |
    | :data:`SENSOR_QOS` | best effort | volatile | 5 | friction estimate (publisher), plain sensor subscriptions |
    | :data:`SENSOR_QOS_LATEST` | best effort | volatile | 1 | the loop's sensor subscriptions: only the newest sample matters |
    | :data:`COMMAND_QOS` | reliable | volatile | 10 | valve command (lockstep counts on every command arriving) |
    | :data:`SETPOINT_QOS` | reliable | volatile | 1 | setpoint subscriptions (any publisher) |
    | :data:`SETPOINT_LATCHED_QOS` | reliable | transient local | 1 | the ``setpoint`` tool's publisher; the late-join subscription |
    | :data:`TRAJECTORY_QOS` | reliable | volatile | 64 | setpoint trajectory subscriptions that hear any publisher (samples come ahead of their stamps, in bursts) |
    | :data:`TRAJECTORY_LATCHED_QOS` | reliable | transient local | 64 | ``setpoint sine``'s trajectory publisher; the controller's second trajectory subscription, which gets its first samples whatever the order of discovery |
    | :data:`ESTOP_QOS` | reliable | volatile | 10 | e-stop and e-stop reset |
    | :data:`STATUS_QOS` | reliable | volatile | 10 | ``bridge_diagnostics`` (1 Hz) |
    | :data:`CLOCK_QOS` | best effort | volatile | 1 | ``/clock`` as rclpy's TimeSource subscribes to it |
    | :data:`LOCKSTEP_STREAM_QOS` | reliable | transient local | 10000 | plant_sim's sensor publishers in lockstep |
    | :data:`LOCKSTEP_OUTPUT_QOS` | reliable | transient local | 10 | the command and the estimate of sim-time nodes (lockstep) |
    | :data:`LOCKSTEP_INPUT_QOS` | reliable | transient local | 1 | what a lockstep node waits for: the sim-time nodes' sensor readers, plant_sim's command and estimate readers |

Lockstep (plant_sim ``clock_mode: lockstep``, the other nodes ``use_sim_time``) is a chain of
one-shot messages: plant_sim publishes sample k and waits for its command (and estimate), which wait
for the sample. A volatile reader that discovers its writer late loses what came before, and a
best-effort one may lose it later; either would leave the chain waiting for a re-send after
``lockstep_resend_timeout`` (the start was exactly that: the first sample re-sent in 1 of 1
close-the-loop cycles). With reliable transient-local endpoints of depth 1 on the waiting side, the
newest message is delivered whenever the reader matches (the writer's history) and repaired when
lost: the start handshake of the lockstep cannot be missed. Only lockstep uses these (the real-time
loop stays best effort keep-last-1; a rig never runs in sim time, so a late-joining bridge can never
get an old command from a history).
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data


def _profile(reliable: bool, depth: int, transient_local: bool = False) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE)


SENSOR_QOS = qos_profile_sensor_data  # best effort, keep last 5, volatile
# Sensor and diagnostics *publishers* are reliable with a deep history: the loop's best-effort
# keep-last-1 subscriptions match them unchanged (no acknowledgements, the newest sample), while a
# reliable recorder gets a sample it missed repaired from the history. A recorder beside the
# lockstep graph on 2 busy cores lost 200-4000 best-effort diagnostics in a row (Fast DDS' shared
# memory port queue overflows while the recorder is descheduled). Keep-last: a slow recorder never
# blocks the writer (the oldest unacknowledged samples are dropped): 10000 samples (10 s at 1 kHz) of
# history, because with 1000 a recorder 1000 samples behind lost exactly 999 in a row.
STREAM_QOS = _profile(True, 10000)
SENSOR_QOS_LATEST = _profile(False, 1)
COMMAND_QOS = _profile(True, 10)
SETPOINT_QOS = _profile(True, 1)
SETPOINT_LATCHED_QOS = _profile(True, 1, transient_local=True)
TRAJECTORY_QOS = _profile(True, 64)  # samples come ahead of their stamps, several at once after a skipped tick
# the start handshake of `setpoint sine` (setpoint.py): its transient-local writer waits until the controller's
# transient-local reader of this profile has acknowledged the first samples. A volatile reader cannot prove that: one
# that discovers the writer after the writer discovered it acknowledges, and drops, what was sent before
TRAJECTORY_LATCHED_QOS = _profile(True, 64, transient_local=True)
ESTOP_QOS = _profile(True, 10)
STATUS_QOS = _profile(True, 10)  # bridge_diagnostics (1 Hz counters)
# what rclpy's TimeSource subscribes with. (Reliable /clock was tried: a lost sample held every later
# one back until the writer's heartbeat repaired it, stalling `setpoint sine` for ~250 ms.)
CLOCK_QOS = _profile(False, 1)
LOCKSTEP_STREAM_QOS = _profile(True, 10000, transient_local=True)
LOCKSTEP_OUTPUT_QOS = _profile(True, 10, transient_local=True)
LOCKSTEP_INPUT_QOS = _profile(True, 1, transient_local=True)

class LatchedInput:
    """A setpoint-like input that hears every publisher and the last sample of transient-local ones.

    One reliable volatile subscription for the node's life. A 10 Hz (wall) look at the graph: for every
    transient-local publisher of the topic not seen before, a transient-local subscription is created
    that receives that publisher's last sample (what it published before the volatile subscription
    was matched, or before this node existed). It is removed after its first sample, or once the
    publishers it was opened for have left the graph; never on a timer, so a publisher that waits until
    it sees this subscription matched and then publishes (``setpoint step``, the lockstep driver's
    ``hold``) is certain to be heard: the start handshake. Its sample is used only if the volatile
    subscription delivered nothing since it was created (the same sample reaches both; an older one
    never overrides a live one). Where no transient-local publisher exists, default-QoS publishers
    never meet an incompatible subscription; its incompatible-QoS events are not logged.

    Parameters
    ----------
    node : rclpy.node.Node
        The node the subscriptions belong to.
    msg_type, topic :
        Message type and (relative) topic name.
    callback : callable
        Called with each message used.
    """

    def __init__(self, node, msg_type, topic: str, callback):
        from rclpy.clock import Clock, ClockType

        self._node, self._type, self._callback = node, msg_type, callback
        self.subscription = node.create_subscription(msg_type, topic, self._on_live, SETPOINT_QOS)
        self._topic = self.subscription.topic_name  # resolved
        self.live_samples = 0
        self.history_samples = 0
        self._seen: set = set()  # endpoint gids of the transient-local publishers handled
        self._late = None
        self._open_for: set = set()  # gids of the publishers the transient-local subscription was opened for
        self._live_at_open = 0
        self._late_done = False
        self._count = 0  # publishers of the topic at the last look
        # steady clock: with use_sim_time a ROS-time timer would stand still while lockstep waits
        node.create_timer(0.1, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def history_open(self) -> bool:
        """True while the transient-local (history) subscription is open."""
        return self._late is not None

    def _on_live(self, msg) -> None:
        self.live_samples += 1
        self._callback(msg)

    def _on_history(self, msg) -> None:
        if self._late is None or self._late_done:
            return
        self._late_done = True
        if self.live_samples == self._live_at_open:
            self.history_samples += 1
            self._callback(msg)

    def _poll(self) -> None:
        from rclpy.event_handler import SubscriptionEventCallbacks

        if self._late is not None:  # removed from the timer, never from inside its own callback
            if not self._late_done:
                present = {tuple(i.endpoint_gid) for i in self._node.get_publishers_info_by_topic(self._topic)}
                if present & self._open_for:
                    return  # still waiting for the sample of a publisher that is there
            self._node.destroy_subscription(self._late)
            self._late = None
            return
        # the publisher count first (4 us): the full query (~100 us, in the 1 kHz controller's thread)
        # only when it changed
        count = self._node.count_publishers(self._topic)
        if count == self._count:
            return
        self._count = count
        new = {tuple(i.endpoint_gid) for i in self._node.get_publishers_info_by_topic(self._topic)
               if i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL} - self._seen
        if new:
            self._seen |= new
            self._open_for = new
            self._live_at_open, self._late_done = self.live_samples, False
            self._late = self._node.create_subscription(
                self._type, self._topic, self._on_history, SETPOINT_LATCHED_QOS,
                event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _e: None))


def reader_matched(node, publisher, reader_node: str = "smc_controller", durability=None) -> bool:
    """True when ``reader_node`` has a subscription to ``publisher``'s topic (of ``durability``, if
    given) and every subscription discovered so far is matched to ``publisher`` (writer side).

    The first half of the start handshake (``setpoint``, the lockstep driver's ``hold``): wait for it
    with a transient-local reader, publish, then ``publisher.wait_for_all_acked``. A transient-local
    reader that the writer has matched gets the sample whatever the order of discovery, and its
    acknowledgement means it has it.

    Parameters
    ----------
    node : rclpy.node.Node
        The publishing node.
    publisher : rclpy.publisher.Publisher
        Its publisher.
    reader_node : str, optional
        Name of the node whose subscription is waited for.
    durability : rclpy.qos.DurabilityPolicy, optional
        Durability the subscription must have.

    Returns
    -------
    bool
        Whether the handshake's first half is complete.
    """
    infos = node.get_subscriptions_info_by_topic(publisher.topic_name)
    return publisher.get_subscription_count() >= len(infos) and any(
        i.node_name == reader_node and (durability is None or i.qos_profile.durability == durability) for i in infos)
