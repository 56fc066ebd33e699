"""Calls the service through the Python client that openapi-python-client generated from our
OpenAPI document (tests/openapi_tools.rs runs this). Usage:

    python client_check.py GENERATED_DIR BASE_URL EXAMPLE_JSON

Prints one JSON object with what the typed client parsed, for the Rust test to compare with
the service's own HTTP answer.
"""

import json
import sys

sys.path.insert(0, sys.argv[1])

from slopesteer_client import Client  # noqa: E402
from slopesteer_client.api.presets import preset  # noqa: E402
from slopesteer_client.api.solve import solve  # noqa: E402
from slopesteer_client.models import ErrorBody, SolveRequest, SolveResponse  # noqa: E402

client = Client(base_url=sys.argv[2], raise_on_unexpected_status=True)
with open(sys.argv[3]) as f:
    example = json.load(f)

ok = solve.sync_detailed(client=client, body=SolveRequest.from_dict(example))
assert ok.status_code == 200, ok.status_code
answer = ok.parsed
assert isinstance(answer, SolveResponse), type(answer)

bad_request = json.loads(json.dumps(example))
bad_request["terrain"]["slope_deg"] = 70
bad = solve.sync_detailed(client=client, body=SolveRequest.from_dict(bad_request))
assert bad.status_code == 400, bad.status_code
assert isinstance(bad.parsed, ErrorBody), type(bad.parsed)

found = preset.sync_detailed(client=client, kind="vehicle", name="bv206_class")
missing = preset.sync_detailed(client=client, kind="vehicle", name="tank")

print(
    json.dumps(
        {
            "status": str(answer.status.value if hasattr(answer.status, "value") else answer.status),
            "feasible": answer.feasible,
            "steering_moment_n_m": answer.vehicle.steering_moment_n_m,
            "tractive_force_n": [t.tractive_force_n for t in answer.tracks],
            "track_names": [str(t.track.value if hasattr(t.track, "value") else t.track) for t in answer.tracks],
            "iterations": answer.solver.iterations,
            "bad_status": bad.status_code,
            "bad_error": bad.parsed.error,
            "bad_field": bad.parsed.violations[0].field,
            "preset_status": found.status_code,
            "missing_status": missing.status_code,
        }
    )
)
