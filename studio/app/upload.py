"""An upload button that tells a refused file from an accepted one in viser's own toast.

viser's client shows "File uploaded successfully." once the server has acknowledged the
last part of a file, before the server has looked at it, so a refused import also got the
green toast. ``CheckedUpload`` runs ``check(content, name)`` in the same step of viser's event
loop in which viser acknowledges that last part, and for a refused file removes the
client's upload toast (its id is ``"upload-" + transfer_uuid``) in the same websocket
batch as the acknowledgement: the client handles both together, so the green toast is
never drawn. The refusal itself is shown by the caller's ``on_upload`` handler.

viser also broadcasts its upload acknowledgements to every browser tab: another tab on the
same studio, which has no upload of that id, then showed a toast "Uploading undefined
(1.9K)" with "File uploaded successfully.". ``CheckedUpload`` sends each acknowledgement
to the tab that uploads (``route_acks``), and a refusal's toast removal with it, so the
two still reach that tab in one batch.

This leans on viser 1.x internals (the server's message handlers, its file-transfer state
and its notification messages), all of it here: ``tests/test_app_browser.py`` and
``tests/test_app_words.py`` check it against the real client.
"""

from __future__ import annotations

from typing import Callable

from viser import _messages


class CheckedUpload:
    """Wraps ``gui.add_upload_button(...)``; ``check(content, name)`` raises to refuse a file."""

    def __init__(self, server, button, check: Callable[[bytes, str], object]):
        self.server, self.button, self.check = server, button, check
        self._parts: dict[str, list[int]] = {}     # transfer -> [parts expected, parts seen]
        self._clients: dict[str, object] = {}    # transfer -> the uploading client's id
        ws = server._websock_server
        ws.register_handler(_messages.FileTransferStartUpload, self._on_start)
        ws.register_handler(_messages.FileTransferPart, self._on_part)
        route_acks(server)

    @property
    def _uuid(self) -> str:
        return self.button._impl.uuid

    def _on_start(self, client_id, message) -> None:
        if message.source_component_uuid != self._uuid:
            return
        self._clients[message.transfer_uuid] = client_id
        if message.part_count == 0:            # viser finished it already (empty file)
            self._checked(message.transfer_uuid)
        else:
            self._parts[message.transfer_uuid] = [message.part_count, 0]

    def _on_part(self, client_id, message) -> None:
        count = self._parts.get(message.transfer_uuid)
        if count is None:
            return
        count[1] += 1
        if count[1] >= count[0]:               # viser has just acknowledged the last part
            del self._parts[message.transfer_uuid]
            self._checked(message.transfer_uuid)

    def _checked(self, transfer_uuid: str) -> None:
        client_id = self._clients.pop(transfer_uuid, None)
        value = self.button.value
        try:
            self.check(value.content if value is not None else b"",
                       value.name if value is not None else "")
        except Exception:
            # Right behind viser's acknowledgement, on the same (the uploader's) buffer.
            remove = _messages.RemoveNotificationMessage("upload-" + transfer_uuid)
            client = self.server.get_clients().get(client_id)
            if client is not None:
                client._websock_connection.queue_message(remove)
            else:
                self.server.gui._websock_interface.queue_message(remove)


def route_acks(server) -> None:
    """Send viser's upload acknowledgements only to the tab whose upload they acknowledge
    (viser queues them on the broadcast buffer); installed once per server."""
    gui = server.gui
    iface = gui._websock_interface
    if getattr(iface, "_studio_routes_acks", False):
        return
    broadcast = iface.queue_message

    def queue_message(message) -> None:
        if isinstance(message, _messages.FileTransferPartAck):
            state = gui._current_file_upload_states.get(message.transfer_uuid)
            client = (server.get_clients().get(state["client_id"]) if state is not None
                      else None)
            if client is not None:
                client._websock_connection.queue_message(message)
                return
        broadcast(message)

    iface.queue_message = queue_message
    iface._studio_routes_acks = True
