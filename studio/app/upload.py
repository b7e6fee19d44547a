"""An upload button that tells a refused file from an accepted one in viser's own toast.

viser's client shows "File uploaded successfully." once the server has acknowledged the
last part of a file, before the server has looked at it, so a refused import also got the
green toast. ``CheckedUpload`` runs ``check(content, name)`` in the same step of viser's event
loop in which viser acknowledges that last part, and for a refused file removes the
client's upload toast (its id is ``"upload-" + transfer_uuid``) in the same websocket
batch as the acknowledgement: the client handles both together, so the green toast is
never drawn. The refusal itself is shown by the caller's ``on_upload`` handler.

This leans on viser 1.x internals (the server's message handlers and its notification
messages), all of it here: ``tests/test_app_browser.py`` checks it against the real client.
"""

from __future__ import annotations

from typing import Callable

from viser import _messages


class CheckedUpload:
    """Wraps ``gui.add_upload_button(...)``; ``check(content, name)`` raises to refuse a file."""

    def __init__(self, server, button, check: Callable[[bytes, str], object]):
        self.server, self.button, self.check = server, button, check
        self._parts: dict[str, list[int]] = {}     # transfer -> [parts expected, parts seen]
        ws = server._websock_server
        ws.register_handler(_messages.FileTransferStartUpload, self._on_start)
        ws.register_handler(_messages.FileTransferPart, self._on_part)

    @property
    def _uuid(self) -> str:
        return self.button._impl.uuid

    def _on_start(self, client_id, message) -> None:
        if message.source_component_uuid != self._uuid:
            return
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
        value = self.button.value
        try:
            self.check(value.content if value is not None else b"",
                       value.name if value is not None else "")
        except Exception:
            # Queued on the broadcast buffer, right behind viser's acknowledgement.
            self.server.gui._websock_interface.queue_message(
                _messages.RemoveNotificationMessage("upload-" + transfer_uuid))
