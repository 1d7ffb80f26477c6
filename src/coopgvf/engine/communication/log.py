"""The message log of a run (:class:`CommunicationLog`) and its xarray conversion."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    import xarray

__all__ = ["STATUS_NAMES", "CommunicationLog", "communication_log_to_xarray"]

#: The fate of a message, as stored in :attr:`CommunicationLog.status` (index = code).
STATUS_NAMES = ("delivered", "lost", "stale", "discarded", "in_flight")
DELIVERED, LOST, STALE, DISCARDED, IN_FLIGHT = range(5)


@dataclass
class CommunicationLog:
    """Every message of a run, one row each, and the directed links they travelled on.

    ``links[k] = (sender, receiver)`` (agents numbered from 1). Per message (shape
    ``(n_messages,)``, in the order sent): ``link`` (index into ``links``), ``t_sent``,
    ``t_received`` (arrival time, NaN if lost or still in flight at the end),
    ``t_applied`` (the step boundary at which it was processed, NaN if not), ``theta`` and
    ``thetadot`` (the values sent) and ``status`` (code into :data:`STATUS_NAMES`:
    delivered, lost, stale = arrived after a newer one and ignored, discarded = the receiver
    was inactive, in_flight = not arrived by the end). Continuous communication sends no
    messages.
    """

    links: tuple[tuple[int, int], ...]
    link: NDArray[np.int64]
    t_sent: NDArray[np.float64]
    t_received: NDArray[np.float64]
    t_applied: NDArray[np.float64]
    theta: NDArray[np.float64]
    thetadot: NDArray[np.float64]
    status: NDArray[np.int8]
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def n_messages(self) -> int:
        return int(self.link.shape[0])

    @property
    def tail(self) -> NDArray[np.int64]:
        """Sender of each message (agent number)."""
        ends = np.array(self.links, dtype=np.int64).reshape(-1, 2)
        return ends[self.link, 0]

    @property
    def head(self) -> NDArray[np.int64]:
        """Receiver of each message (agent number)."""
        ends = np.array(self.links, dtype=np.int64).reshape(-1, 2)
        return ends[self.link, 1]

    def link_counts(self) -> dict[str, NDArray[np.int64]]:
        """Per link (shape ``(L,)``): ``sent`` and one count per status."""
        n_links = len(self.links)
        out = {"sent": np.bincount(self.link, minlength=n_links).astype(np.int64)}
        for code, name in enumerate(STATUS_NAMES):
            out[name] = np.bincount(
                self.link[self.status == code], minlength=n_links
            ).astype(np.int64)
        return out

    def summary(self) -> dict[str, int]:
        """Totals: messages sent, and per status."""
        out = {"sent": self.n_messages}
        for code, name in enumerate(STATUS_NAMES):
            out[name] = int(np.count_nonzero(self.status == code))
        return out

    def received(self, sender: int, receiver: int) -> dict[str, NDArray[np.float64]]:
        """``t_sent``, ``t_received``, ``theta`` of the messages ``sender -> receiver`` used."""
        try:
            k = self.links.index((sender, receiver))
        except ValueError:
            raise CoopGVFError(f"there is no link {sender} -> {receiver}") from None
        rows = (self.link == k) & (self.status == DELIVERED)
        return {
            "t_sent": self.t_sent[rows],
            "t_received": self.t_received[rows],
            "theta": self.theta[rows],
        }


def communication_log_to_xarray(log: CommunicationLog) -> xarray.Dataset:
    """The log as an :class:`xarray.Dataset` with a ``message`` and a ``link`` dimension.

    Variables on ``message``: ``tail`` (sender), ``head`` (receiver), ``link_index``, ``t_sent``,
    ``t_received``, ``t_applied``, ``theta``, ``thetadot``, ``status`` (codes with CF
    ``flag_values`` / ``flag_meanings``); on ``link``: ``link_tail``, ``link_head``, ``sent``
    and one count per status. Attributes: the settings and the totals. It can be written
    with ``to_netcdf``.
    """
    import xarray as xr

    ends = np.array(log.links, dtype=np.int64).reshape(-1, 2)
    counts = log.link_counts()
    status_attrs = {
        "flag_values": np.arange(len(STATUS_NAMES), dtype=np.int8),
        "flag_meanings": " ".join(STATUS_NAMES),
    }
    data = {
        "tail": (("message",), log.tail, {"long_name": "sending agent"}),
        "head": (("message",), log.head, {"long_name": "receiving agent"}),
        "link_index": (("message",), log.link.astype(np.int64),
                       {"long_name": "index of the link (position on the link dimension)"}),
        "t_sent": (("message",), log.t_sent, {"units": "s"}),
        "t_received": (("message",), log.t_received,
                       {"units": "s", "long_name": "arrival time (NaN: not received)"}),
        "t_applied": (("message",), log.t_applied,
                      {"units": "s", "long_name": "step boundary at which it was processed"}),
        "theta": (("message",), log.theta, {"long_name": "theta of the sender when sent"}),
        "thetadot": (("message",), log.thetadot, {"units": "1/s"}),
        "status": (("message",), log.status.astype(np.int8), status_attrs),
        "link_tail": (("link",), ends[:, 0], {"long_name": "sending agent"}),
        "link_head": (("link",), ends[:, 1], {"long_name": "receiving agent"}),
    }
    for name, values in counts.items():
        data[name] = (("link",), values, {"long_name": f"messages {name} on the link"})
    attrs = {f"communication_{k}": v for k, v in log.settings.items()}
    attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return xr.Dataset(
        data,
        coords={
            "message": ("message", np.arange(log.n_messages)),
            "link": ("link", [f"{i}->{j}" for i, j in log.links]),
        },
        attrs=attrs,
    )
