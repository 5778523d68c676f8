"""The report: what the book shows and how it is built.  Nothing here
computes a study; it formats what :mod:`spmsm.studies` returns.

* :mod:`~spmsm.report.labels` -- the display names, units and colours;
* :mod:`~spmsm.report.format` -- decimals, rounding, the tables as shown;
* :mod:`~spmsm.report.parameter_table` -- a chapter's parameters as a table;
* :mod:`~spmsm.report.figures` -- the book's figure style, and the figures of
  each chapter (``figures_*``, ``figures_ship`` for the gains to ship);
* :mod:`~spmsm.report.findings` -- the wording of the intro's key findings;
* :mod:`~spmsm.report.notebooks` -- the notebooks' generated parameters cell and
  their execution (side by side, cached by content);
* :mod:`~spmsm.report.book` -- the build: the book's pages, the notebooks, the HTML.
"""
