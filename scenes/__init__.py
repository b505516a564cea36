"""The scenes that ship with tmps, each a file defining ``Params`` and ``build``: installed as the
package ``tmps.scenes``, so that ``python -m tmps NAME`` finds them from any folder
(``python -m tmps --list`` names them; tmps/catalogue.py finds them)."""
