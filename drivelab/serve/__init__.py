"""Putting a trained driver on a real car or an external simulator.

- :mod:`.protocol`: the predictor's ZeroMQ wire format (a JSON header and raw frame bytes);
- :mod:`.server`: ``Predictor`` and ``serve`` (``drivelab serve DRIVER``);
- :mod:`.connector`: ``Connector`` (the client, a Donkey Car part) and the sim connector;
- :mod:`.donkey`: the Donkey simulator's TCP JSON client (``drivelab donkey DRIVER``);
- :mod:`.udacity`: the Udacity simulator's ``drive.py`` role (``drivelab udacity DRIVER``).
"""

from .connector import Connector, ServerUnavailable, drive_through_server

__all__ = ["Connector", "ServerUnavailable", "drive_through_server"]
