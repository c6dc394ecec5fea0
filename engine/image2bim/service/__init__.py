"""The engine as a local HTTP service (``image2bim serve``), which the Revit add-in drives.

``main.create_app(settings)`` is the FastAPI app; ``routes`` the routes (table there); ``settings``
the one ``Settings`` object; ``models`` the typed bodies and the request -> RunOptions mapping;
``jobs`` the job folders and their ``state.json``; ``worker`` the worker processes. Needs the
``serve`` extra (fastapi, uvicorn, python-multipart); nothing here is imported by ``image2bim --help``.
"""
