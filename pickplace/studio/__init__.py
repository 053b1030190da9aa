"""The studio: a local web app over a YOLO dataset, to look at its frames and correct their boxes.

`dataset.py` lists the frames and reads one (its label boxes, or the audit's where the frame was
corrected, and the extractor's proposals); `app.py` is the FastAPI app and its JSON API; the page
is plain HTML/JS in `static/`, served from the package (no build step, no CDN). Corrections are
written to an audit file (`pickplace/data/audit.py`), never into the dataset.
"""
