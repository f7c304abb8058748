"""The course's kernel websocket, with Nagle's algorithm off.

jupyter_server does not set ``TCP_NODELAY`` on the kernel websocket, so a small message written right after
a large one (a widget's status after its image) can sit in the server's socket until the peer's delayed
ACK comes back (Linux holds an ACK for up to 40 ms). Tornado documents the cure
(``WebSocketHandler.set_nodelay``); this is jupyter_server's own connection class with that one call.
``lecture12 lab`` and every student's server on the hub (``lecture12.hub.course``) name it with
``lecture12.environment.NO_DELAY_SERVER_OPTION``.

It is loaded into every student's Jupyter server process, so it imports only jupyter_server: the package's
``__init__`` is lazy, and importing this loads none of the course's numerics (numpy, scipy, python-control,
matplotlib; ``tests/test_imports.py`` keeps it so).
"""

from __future__ import annotations

import socket

from jupyter_server.services.kernels.connection.channels import ZMQChannelsWebsocketConnection

__all__ = ["NoDelayConnection"]


class NoDelayConnection(ZMQChannelsWebsocketConnection):
    """jupyter_server's kernel websocket connection, its socket sending each message at once."""

    def connect(self):
        """Turn Nagle's algorithm off on the websocket's socket, then connect to the kernel as usual."""
        self.websocket_handler.set_nodelay(True)
        try:  # report what the socket says; a socket the client already closed must not stop the connect
            sock = self.websocket_handler.ws_connection.stream.socket
            nodelay = bool(sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)) if sock else False
            self.log.info("lecture12: kernel %s websocket TCP_NODELAY=%d", self.kernel_id, nodelay)
        except (AttributeError, OSError) as error:
            self.log.warning("lecture12: kernel %s websocket TCP_NODELAY unknown: %s", self.kernel_id, error)
        return super().connect()
