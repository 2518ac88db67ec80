"""The time-locked copy of complete2d_accel (issue 22) is proved by the model's own script:
only the y rule's "hold" branch differs (fay := FA instead of 0 at fvy = V), and that branch's
argument is the accelerate branch's.  The proof is true and says nothing past fvy = V."""
import importlib.util
from pathlib import Path

_script = Path(__file__).resolve().parents[4] / "proofs" / "complete2d_accel.py"
_spec = importlib.util.spec_from_file_location("_complete2d_accel_proof", _script)
_module = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_module)
prove = _module.prove
