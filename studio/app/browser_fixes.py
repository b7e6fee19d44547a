"""Fixes sent to every browser tab: JavaScript run once per page before it draws.

``PASSIVE_POINTERDOWN``: viser's client calls ``preventDefault()`` on the pointerdown
of a draggable scene node (``SceneTree.tsx``) inside react-three-fiber's pointerdown
listener, which react-three-fiber registers as passive. The call has no effect there,
but Chrome logs "Unable to preventDefault inside passive event listener invocation."
as a console error on every drag. The fix skips exactly that call: a pointerdown whose
current target is react-three-fiber's event element (the element two levels above the
canvas). Every other preventDefault, including React's own non-passive listeners on
the page root, is untouched.

``EMPTY_UPLOAD``: for a zero-byte file viser's client shows "File uploaded successfully."
by itself, before the server has seen the file (its upload state starts at 0 of 0 bytes,
which it counts as done), so ``upload.CheckedUpload`` cannot withhold the toast of a
refused empty file. The fix hands the client a one-space file of the same name instead
(in the capture phase of the file input's change, before React's handler reads it): the
upload then takes the ordinary path, whose toast a refusal removes, and the studio refuses
it as empty (whitespace is no JSON).

``tab_watch``: viser does not tell the server which tab of the page is shown. The script
hides two of the studio's GUI buttons and presses one when the designer leaves a given
tab (clicks another tab) and the other when they come back to it, so the server can undo
what that tab showed in the shared 3D view (the Replay tab's button colours).
"""

from __future__ import annotations

PASSIVE_POINTERDOWN = """
(() => {
  if (window.__studioPassivePointerdown) return;
  window.__studioPassivePointerdown = true;
  const preventDefault = Event.prototype.preventDefault;
  Event.prototype.preventDefault = function () {
    const t = this.currentTarget;
    if (this.type === "pointerdown" && t instanceof Element &&
        t.querySelector(":scope > div > canvas") !== null) {
      return;   // react-three-fiber's passive listener: the call would be ignored anyway
    }
    return preventDefault.call(this);
  };
})();
"""

EMPTY_UPLOAD = """
(() => {
  if (window.__studioEmptyUpload) return;
  window.__studioEmptyUpload = true;
  document.addEventListener("change", (ev) => {
    const input = ev.target;
    if (!(input instanceof HTMLInputElement) || input.type !== "file" || !input.files ||
        input.files.length !== 1 || input.files[0].size !== 0) return;
    const empty = input.files[0];
    const stand_in = new DataTransfer();
    stand_in.items.add(new File([" "], empty.name, {type: empty.type}));
    input.files = stand_in.files;   // React's onChange, later in this event, reads this one
  }, true);
})();
"""

SCRIPTS = (PASSIVE_POINTERDOWN, EMPTY_UPLOAD)


def install(server) -> None:
    """Queue the scripts for every client, present and future (viser replays them)."""
    from viser import _messages

    for source in SCRIPTS:
        server.gui._websock_interface.queue_message(_messages.RunJavascriptMessage(source=source))


TAB_WATCH = """
(() => {
  const [tab, left, shown] = %s;
  const key = "__studioTabWatch" + tab;
  if (window[key]) return;
  window[key] = true;
  const style = document.createElement("style");
  style.textContent = [left, shown].map((id) =>
    `[id="${id}"], div:has(> [id="${id}"]) { display: none !important; }`).join("\\n");
  document.head.appendChild(style);
  document.addEventListener("click", (ev) => {
    const t = ev.target instanceof Element ? ev.target.closest('[role="tab"]') : null;
    if (t === null) return;
    const button = document.getElementById(t.innerText.trim() === tab ? shown : left);
    if (button !== null) button.click();
  }, true);
})();
"""


def tab_watch(server, tab: str, left, shown) -> None:
    """Press GUI button ``left`` when the page leaves tab ``tab``, ``shown`` when it comes
    back to it; both buttons hidden (every client, present and future)."""
    import json

    from viser import _messages

    ids = json.dumps([tab, left._impl.uuid, shown._impl.uuid])
    server.gui._websock_interface.queue_message(
        _messages.RunJavascriptMessage(source=TAB_WATCH % ids))
