"""The Textual operator console: the app and its single factory (:func:`harps.console.app.create_app`),
the UI-free session controller, the command language, the widgets, panels and screens, scripted
trials, and the stylesheet the console and the replay viewer share."""
