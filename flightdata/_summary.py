"""The text of a results object's ``summary()``, which prints and renders in a notebook.

Modelled on statsmodels' ``Summary``: ``print(result.summary())`` shows the text,
Jupyter shows it as HTML (``_repr_html_``), and the REPL shows the text too, not a
quoted string full of ``\\n``. It lives in the bottom layer so every package's results
(``sysid``, ``detect``, ``reports``) return it; it is text and HTML only, no matplotlib.
"""

from __future__ import annotations

from html import escape

__all__ = ["Summary"]


class Summary(str):
    """A results summary: a ``str`` (so ``str(s)``, ``s.splitlines()`` and ``s == text``
    behave as before) that also renders in a notebook.

    Parameters
    ----------
    text : str
        The summary text, byte-identical for identical inputs.
    title : str, optional
        Shown as the HTML caption (not part of the text).

    Examples
    --------
    >>> s = Summary("VARX(na=2, nb=2, nk=1)\\n  N = 300 samples", title="VARX")
    >>> print(s)
    VARX(na=2, nb=2, nk=1)
      N = 300 samples
    >>> s == "VARX(na=2, nb=2, nk=1)\\n  N = 300 samples"
    True
    >>> s._repr_html_().startswith('<div class="fdi-summary">')
    True
    """

    title: str

    def __new__(cls, text: str, title: str = "") -> Summary:
        obj = super().__new__(cls, text)
        obj.title = str(title)
        return obj

    def __repr__(self) -> str:
        return str.__str__(self)

    def __str__(self) -> str:
        return str.__str__(self)

    def as_text(self) -> str:
        """The plain text (a built-in ``str``)."""
        return str.__str__(self)

    def _repr_html_(self) -> str:
        """HTML for Jupyter: the title in bold, the text preformatted and escaped."""
        head = f"<b>{escape(self.title)}</b>" if self.title else ""
        body = escape(str.__str__(self))
        return (
            f'<div class="fdi-summary">{head}<pre style="font-family: monospace; '
            f'white-space: pre; line-height: 1.25;">{body}</pre></div>'
        )

    def _repr_pretty_(self, p, cycle: bool) -> None:  # IPython's plain-text display
        p.text(str.__str__(self))
