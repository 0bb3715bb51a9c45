"""The one error the export raises."""


class ExportError(Exception):
    """A scene the engine cannot render, with a message naming the object and the problem."""
