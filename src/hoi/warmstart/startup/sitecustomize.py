"""hoi's start-up hook for the jobs of a warm run: ``hoi.warmstart.WarmStart.start`` puts this folder first on the
jobs' ``PYTHONPATH``, so every Python they start runs this while it starts. In a Snakemake job script's interpreter
it hands the job to the warm server before Snakemake's preamble (``hoi.warmstart.client.hand_over_at_startup``); in
any other, and where no server answers, it returns and the interpreter goes on, with the next ``sitecustomize`` on
the path (a Python's own, if it has one) run as it would have been.

It loads ``hoi/warmstart/client.py`` from beside this folder by its path: the client must not import the ``hoi``
package of some other installation, nor anything but the standard library.
"""


def _start() -> None:
    import importlib.machinery
    import importlib.util
    import os
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    try:
        spec = importlib.util.spec_from_file_location("_hoi_warm_client", os.path.join(here, "..", "client.py"))
        client = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(client)
        client.hand_over_at_startup()  # returns only where the job did not run warm
    except Exception as e:  # noqa: BLE001 - a broken hook must never stop an interpreter: the job runs as usual
        sys.stderr.write(f"hoi warm start-up hook: {type(e).__name__}: {e}\n")
    # the next sitecustomize on the path, which this one shadows
    rest = [p for p in sys.path if os.path.abspath(p or ".") != here]
    spec = importlib.machinery.PathFinder.find_spec("sitecustomize", rest)
    if spec is not None and spec.loader is not None:
        module = importlib.util.module_from_spec(spec)
        sys.modules["sitecustomize"] = module
        spec.loader.exec_module(module)


_start()
