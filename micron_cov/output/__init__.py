"""Everything a command writes or shows: result files, terminal tables, figures, the result directory.

The top of the house beside the command line: it may read any analysis's results, and no
analysis imports it. ``outdir`` stages a command's files and publishes them whole
(``ResultWriter``); ``results``, ``evaluation_files`` and ``identify_files`` write the files,
``tables`` the terminal tables, ``plots`` the figures.
"""
