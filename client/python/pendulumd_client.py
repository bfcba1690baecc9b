"""pendulumd_client: a Python client for the pendulumd HTTP API.

One module, standard library only (urllib, json), for notebooks and
scripts. Each method mirrors one endpoint and takes the same dicts as the
HTTP bodies (see the daemon's /openapi.json); results are the JSON documents
as plain dicts of lists. Results that hold series (simulations,
predictions, comparisons, loss histories) are `Result` objects: still plain
dicts, with `to_numpy()` and `to_pandas()` for when those libraries are
installed.

    from pendulumd_client import Client
    c = Client("http://127.0.0.1:8080")            # token=... when the daemon wants one
    sim = c.simulate({"y0": [0.3, 1.0, 0, 0], "t_span": [0, 10], "n_points": 1001})
    m = c.train({"simulation_id": sim["id"], "network": {"hidden_layers": 2, "width": 16}})
    m = c.wait(m["id"], progress=True)
    cmp = c.compare(m["id"]).to_pandas()
    ds = c.upload_dataset(t, {"x": x, "theta": theta}, sigma={"x": 1e-3, "theta": 2e-3})
    fit = c.fit({"dataset_id": ds["id"], "free": ["k1", "l", "y0.theta"]}, wait=True)
    sw = c.sweep({"base": {"y0": [0, 0.1, 0, 0], "t_span": [0, 10], "n_points": 101},
                  "vary": {"y0.theta": {"linspace": [0.1, 1.0, 10]}, "params.k1": [3, 5]}})
    cols = sw.to_numpy()                            # {"y0.theta": array, "final.theta": array, ...}
    v2 = c.train_version("case5", {"simulation_id": sim["id"]}, init_from="case5@1")
    c.set_alias("case5", "production", 2); c.tag("case5@2", add=["best"])
    table = c.compare(["case5@1", "case5@2"], against="reference")["table"]

Every error answer of the daemon raises PendulumdError, which carries the
problem document (RFC 9457); str() gives its title, detail and each field
message, so a notebook shows at once what to fix.
"""

import json
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

__all__ = ["Client", "Result", "PendulumdError", "JobFailed", "to_numpy", "to_pandas"]
__version__ = "0.1.0"

STATE = ("x", "theta", "v", "omega")
TERMINAL = ("succeeded", "failed", "cancelled")


class PendulumdError(Exception):
    """An error answer of the daemon (or no answer at all).

    status   HTTP status (0 when the daemon could not be reached)
    title    the problem's title ("Unprocessable Content")
    detail   what went wrong, in one sentence
    errors   list of {"field", "message"} for invalid requests
    problem  the whole problem document as sent (a dict), or None
    method, url  the request that failed
    """

    def __init__(self, status, problem, method="", url=""):
        self.status = status
        self.problem = problem
        self.method = method
        self.url = url
        p = problem if isinstance(problem, dict) else {}
        self.title = p.get("title") or ("HTTP %d" % status if status else "Connection failed")
        self.detail = p.get("detail") or p.get("error") or ""
        self.errors = list(p.get("errors") or [])
        super().__init__(self.__str__())

    def _detail_without_fields(self):
        """The detail without what the field lines say: the daemon's detail
        for an invalid request is "3 invalid fields: FIRST MESSAGE", and the
        lines below list every message, so the first would show twice."""
        d = self.detail
        for e in self.errors:
            msg = e.get("message", "")
            if msg and d.endswith(": " + msg):
                return d[:-len(msg) - 2]
            if msg and d == msg:
                return ""
        return d

    @property
    def fields(self):
        """{field: message} of the invalid fields."""
        return {e.get("field", ""): e.get("message", "") for e in self.errors}

    def __str__(self):
        head = self.title + (" (%d)" % self.status if self.status else "")
        detail = self._detail_without_fields()
        if detail:
            head += ": " + detail
        lines = [head]
        for e in self.errors:
            field, msg = e.get("field", ""), e.get("message", "")
            named = field and field in msg.replace(":", " ").split()
            lines.append("  - " + (msg if not field or named else field + ": " + msg))
        if self.problem and self.problem.get("errors_truncated"):
            lines.append("  - (more errors left out)")
        return "\n".join(lines)


class JobFailed(PendulumdError):
    """wait(): the job (a model's training or a fit) ended failed or
    cancelled. .job is its document as last seen (.model too, for a model)."""

    def __init__(self, doc):
        self.job = self.model = doc
        status = doc.get("status")
        kind = _kind(doc.get("id", ""))
        why = doc.get("error") or ("cancelled" if status == "cancelled" else "no reason given")
        title = {"fit": "Fit", "sweep": "Sweep"}.get(kind, "Training")
        super().__init__(0, {"title": "%s %s" % (title, status),
                             "detail": "%s %s: %s" % (kind, doc.get("id"), why)})


def _kind(job_id):
    """What a job id or reference names: "fit", "sweep" or "model"."""
    job_id = str(job_id)
    return "fit" if job_id.startswith("fit_") else "sweep" if job_id.startswith("swp_") else "model"


# ---- numpy / pandas helpers ------------------------------------------------------


def _need(module, what):
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(
            "%s needs %s, which is not installed here (pip install %s, or apt install "
            "python3-%s); the result itself is a plain dict of lists and works without it"
            % (what, module, module, module)) from None


def _columns(result):
    """The series of a result as an ordered {name: list}: one index column
    first (t or epoch), then one list per quantity."""
    r = result
    if isinstance(r.get("columns"), dict):               # loss history, sweep (a dataset's is a list)
        return dict(r["columns"])
    if "t" not in r:
        raise ValueError("this result holds no series (ask with fields='all')")
    cols = {"t": r["t"]}
    if "reference" in r:                                 # comparison
        for part in ("reference", "pinn", "abs_error"):
            for k in STATE:
                cols["%s_%s" % (k, part)] = r[part][k]
        return cols
    for k in STATE:
        if k in r["y"]:                                  # a dataset holds its measured ones
            cols[k] = r["y"][k]
    if isinstance(r.get("energy"), dict) and "values" in r["energy"]:
        cols["energy"] = r["energy"]["values"]
    return cols


def to_numpy(result):
    """{name: numpy array} of a result's series (null -> nan). For a
    simulation: t, x, theta, v, omega, energy; a prediction: t and the
    state; a comparison: t and x_reference, x_pinn, x_abs_error, ... ; a
    history or a sweep: its columns (a sweep's "status" as strings, a
    missing figure as nan). Needs numpy."""
    np = _need("numpy", "to_numpy()")
    out = {}
    for k, v in _columns(result).items():
        if any(isinstance(x, str) for x in v):
            out[k] = np.array(v)
        else:
            out[k] = np.array([np.nan if x is None else x for x in v], dtype=float)
    return out


def to_pandas(result):
    """The series as a pandas DataFrame indexed by t (epoch for a loss
    history; a sweep's runs keep their run number). Needs pandas."""
    pd = _need("pandas", "to_pandas()")
    cols = {k: v if any(isinstance(x, str) for x in v) else [float("nan") if x is None else x for x in v]
            for k, v in _columns(result).items()}
    df = pd.DataFrame(cols)
    index = "t" if "t" in cols else "epoch" if "epoch" in cols else None
    return df.set_index(index) if index else df                    # a sweep: one row per run


class Result(dict):
    """A JSON result: a plain dict, plus to_numpy() and to_pandas()."""

    def to_numpy(self):
        return to_numpy(self)

    def to_pandas(self):
        return to_pandas(self)


# ---- the client ------------------------------------------------------------------


def _q(s):
    return urllib.parse.quote(str(s), safe="")


class Client:
    """A connection to one daemon.

    url      base URL, e.g. http://127.0.0.1:8080 (default: $PENDULUMD_URL,
             else http://127.0.0.1:8080)
    token    bearer token when the daemon runs with --api-token-file
             (default: $PENDULUMD_TOKEN)
    timeout  seconds per request
    """

    def __init__(self, url=None, token=None, timeout=120.0):
        self.url = (url or os.environ.get("PENDULUMD_URL") or "http://127.0.0.1:8080").rstrip("/")
        self.token = token if token is not None else os.environ.get("PENDULUMD_TOKEN") or None
        self.timeout = timeout

    def __repr__(self):
        return "Client(%r%s)" % (self.url, ", token=..." if self.token else "")

    # -- transport --

    def request(self, method, path, body=None, query=None, ctype=None, raw=False, retries=3):
        """One request. body: a dict (sent as JSON) or bytes; query: dict
        (None values left out, a list repeats its key). Returns the decoded JSON (None for 204), or
        the bytes when raw. Raises PendulumdError."""
        url = self.url + path
        if query:
            q = {k: ("true" if v is True else "false" if v is False else v)
                 for k, v in query.items() if v is not None}
            if q:                                        # a list repeats its key (?tag=a&tag=b)
                url += "?" + urllib.parse.urlencode(q, doseq=True)
        headers = {"Accept": "application/json, application/problem+json, */*"}
        data = None
        if body is not None:
            if isinstance(body, (bytes, bytearray)):
                data, headers["Content-Type"] = bytes(body), ctype or "application/octet-stream"
            else:
                data, headers["Content-Type"] = json.dumps(body).encode(), "application/json"
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        for attempt in range(retries + 1):
            req = urllib.request.Request(url, data=data, method=method, headers=headers)
            try:
                with urllib.request.urlopen(req, timeout=self.timeout) as r:
                    payload = r.read()
                    if r.status == 204 or not payload:
                        return None
                    if raw:
                        return payload
                    if "json" not in (r.headers.get("Content-Type") or ""):
                        return payload.decode("utf-8")
                    return json.loads(payload)
            except urllib.error.HTTPError as e:
                payload = e.read()
                retry_after = e.headers.get("Retry-After")
                # A busy database is transient: safe to retry reads and deletes.
                if e.code == 503 and retry_after and method in ("GET", "DELETE") and attempt < retries:
                    time.sleep(min(float(retry_after or 1), 5.0))
                    continue
                raise PendulumdError(e.code, self._problem(e.code, payload), method, url) from None
            except (urllib.error.URLError, OSError) as e:
                reason = getattr(e, "reason", e)
                raise PendulumdError(0, {"title": "Cannot reach pendulumd",
                                         "detail": "%s %s: %s" % (method, url, reason)},
                                     method, url) from None

    @staticmethod
    def _problem(status, payload):
        try:
            doc = json.loads(payload)
            if isinstance(doc, dict):
                return doc
        except ValueError:
            pass
        text = payload.decode("utf-8", "replace").strip()[:300]
        return {"title": "HTTP %d" % status, "status": status, "detail": text}

    # -- health --

    def health(self):
        """GET /healthz: {"status": "ok"}."""
        return self.request("GET", "/healthz")

    def ready(self):
        """GET /readyz: {"status": "ready", "schema_version": N}."""
        return self.request("GET", "/readyz")

    # -- simulations --

    def simulate(self, spec, fields=None, events=None, sensitivities=None):
        """POST /v1/simulations: run RK45 now on a SimulationSpec dict
        ({"params": {...}, "y0": [...], "t_span": [...], "n_points": N, ...}).
        fields="summary" leaves out the series. events (a list of
        {"name", "variable", "value", "direction", "terminal"}) and
        sensitivities (names such as "k1", "y0.theta") are written into a
        copy of spec: the result then has "events" ({name: {"t", "y"}}) and
        "sensitivities" ({name: {"x": [...], ...}}: dy/dq on the grid)."""
        spec = dict(spec)
        if events is not None:
            spec["events"] = list(events)
        if sensitivities is not None:
            spec["sensitivities"] = list(sensitivities)
        return Result(self.request("POST", "/v1/simulations", spec, {"fields": fields}))

    def get_simulation(self, sim_id, fields=None, format=None):
        """GET /v1/simulations/{id}. format="csv" returns the CSV text."""
        doc = self.request("GET", "/v1/simulations/" + _q(sim_id), query={"fields": fields, "format": format})
        return doc if isinstance(doc, str) else Result(doc)

    def simulations(self, limit=None, cursor=None, **filters):
        """GET /v1/simulations: one page, newest first: {"items": [...],
        "next_cursor": str or None}; pass next_cursor back for the next.
        filters: tag ("a" or ["a", "b"]: every one must be carried), status
        (a solver status: "success", "step_limit", ...), created_after,
        created_before (RFC 3339 or a date), as on every list."""
        return self._list("/v1/simulations", limit, cursor, filters)

    def iter_simulations(self, limit=100, **filters):
        """Every simulation, newest first, page after page (filters as
        simulations())."""
        return self._pages(lambda limit, cursor: self.simulations(limit, cursor, **filters), limit)

    def delete_simulation(self, sim_id, cascade=False):
        """DELETE /v1/simulations/{id}; cascade=True also deletes the models
        trained on it."""
        self.request("DELETE", "/v1/simulations/" + _q(sim_id), query={"cascade": True if cascade else None})

    # -- models --

    def train(self, spec):
        """POST /v1/models: queue a training job from a TrainingSpec dict
        ({"simulation_id": ...} or {"simulation": {...}}, "network",
        "training", "name"). Returns the model (status "queued" or "running")."""
        return self.request("POST", "/v1/models", spec)

    def model(self, model_id):
        """GET /v1/models/{id} (id or name): status, progress, losses, metrics;
        a queued one its queue_position and estimated_start (see jobs())."""
        return self.request("GET", "/v1/models/" + _q(model_id))

    def models(self, limit=None, cursor=None, status=None, **filters):
        """GET /v1/models: one page, newest first. status: a job state
        (queued, running, succeeded, failed, cancelled); filters: tag,
        name_prefix, created_after, created_before (see simulations())."""
        return self._list("/v1/models", limit, cursor, dict(filters, status=status))

    def iter_models(self, limit=100, status=None, **filters):
        """Every model, newest first, page after page."""
        return self._pages(lambda limit, cursor: self.models(limit, cursor, status, **filters), limit)

    def wait(self, job_id, progress=None, interval=0.5, timeout=None):
        """Poll a job until it ends: a model (id or name), a fit (fit_...)
        or a sweep (swp_...).
        progress: None, True (one updating line on stderr) or a callable
        given each document. Returns the document when it succeeded; raises
        JobFailed when it failed or was cancelled, TimeoutError after
        timeout seconds."""
        if progress is True:
            progress = _print_progress
        get = {"fit": self.get_fit, "sweep": self.get_sweep}.get(_kind(job_id), self.model)
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            m = get(job_id)
            if progress:
                progress(m)
            if m["status"] in TERMINAL:
                if progress is _print_progress:
                    sys.stderr.write("\n")
                if m["status"] != "succeeded":
                    raise JobFailed(m)
                return m
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError("%s still %s after %gs" % (job_id, m["status"], timeout))
            time.sleep(interval)

    def history(self, model_id):
        """GET /v1/models/{id}/history: loss curves as columns (epoch, phase,
        loss, loss_data, loss_physics, loss_ic, lr)."""
        return Result(self.request("GET", "/v1/models/%s/history" % _q(model_id)))

    def predict(self, model_id, body, extrapolate=False, format=None):
        """POST /v1/models/{id}/predict with {"t": [...]} or
        {"t_span": [a, b], "n_points": N}. A time outside the span the model
        was trained on is refused (422 naming t) unless extrapolate=True;
        then the answer's "extrapolated" flags each point. format="csv"
        returns the CSV text."""
        body = dict(body)
        if extrapolate:
            body["extrapolate"] = True
        doc = self.request("POST", "/v1/models/%s/predict" % _q(model_id), body, {"format": format})
        return doc if isinstance(doc, str) else Result(doc)

    def compare(self, models, n_points=None, against=None, format=None, part=None):
        """Models against a reference on one grid.

        One model (an id, name, name@3 or name@alias) and no against: GET
        /v1/models/{id}/compare (PINN, RK45 reference, absolute error and
        metrics). A list of models, or against ("reference", "sim_..." or
        "ds_..."): POST /v1/comparisons, the metrics table ("table") and the
        overlaid trajectories ("models"). format="csv" returns the CSV text
        (the table, or with part="trajectories" the curves)."""
        if isinstance(models, str) and against is None and part is None:
            doc = self.request("GET", "/v1/models/%s/compare" % _q(models),
                               query={"n_points": n_points, "format": format})
            return doc if isinstance(doc, str) else Result(doc)
        body = {"models": [models] if isinstance(models, str) else list(models)}
        if against is not None:
            body["against"] = against
        if n_points is not None:
            body["n_points"] = n_points
        doc = self.request("POST", "/v1/comparisons", body, {"format": format, "part": part})
        return doc if isinstance(doc, str) else Result(doc)

    def cancel(self, model_id):
        """POST /v1/models/{id}/cancel: cancel a queued job at once, ask a
        running one to stop. Returns the model."""
        return self.request("POST", "/v1/models/%s/cancel" % _q(model_id))

    def delete_model(self, model_id):
        """DELETE /v1/models/{id} (cancels its job)."""
        self.request("DELETE", "/v1/models/" + _q(model_id))

    # -- versions and aliases --

    def versions(self, name, limit=None, cursor=None):
        """GET /v1/models/{name}/versions: one page, newest first: each
        version's id, status, metrics, aliases and "changes" (the spec
        fields that differ from the version before)."""
        return self.request("GET", "/v1/models/%s/versions" % _q(name), query={"limit": limit, "cursor": cursor})

    def train_version(self, name, spec, init_from=None):
        """POST /v1/models/{name}/versions: train the next version of name
        from a TrainingSpec dict (as train(); the name comes from the
        path). init_from ("name", "name@2", "name@alias" or "mdl_...")
        starts from that model's weights. Returns the new version (202)."""
        spec = dict(spec)
        if init_from is not None:
            spec["init_from"] = init_from
        return self.request("POST", "/v1/models/%s/versions" % _q(name), spec)

    def aliases(self, name):
        """GET /v1/models/{name}/aliases: {"name", "items": [{"alias",
        "version", "model_id", "set_at"}]}."""
        return self.request("GET", "/v1/models/%s/aliases" % _q(name))

    def set_alias(self, name, alias, version):
        """PUT /v1/models/{name}/aliases/{alias}: point alias at a version
        (a number); name@alias then addresses it wherever a model goes."""
        return self.request("PUT", "/v1/models/%s/aliases/%s" % (_q(name), _q(alias)), {"version": version})

    def delete_alias(self, name, alias):
        """DELETE /v1/models/{name}/aliases/{alias}."""
        self.request("DELETE", "/v1/models/%s/aliases/%s" % (_q(name), _q(alias)))

    # -- tags and notes --

    def patch(self, ref, tags=None, notes=...):
        """PATCH tags (a list: replaces them) and/or notes (text; None
        clears them) of a simulation (sim_...), dataset (ds_...), fit
        (fit_...), sweep (swp_...) or model (any other reference). Left out:
        unchanged. Returns the resource's document."""
        body = {}
        if tags is not None:
            body["tags"] = list(tags)
        if notes is not ...:
            body["notes"] = notes
        return self.request("PATCH", _resource_path(ref), body)

    def tag(self, ref, add=(), remove=(), notes=...):
        """Add and remove tags (keeping the others, in their order) and
        optionally set notes, as patch() does."""
        add, remove = [add] if isinstance(add, str) else list(add), [remove] if isinstance(remove, str) else list(remove)
        have = self.request("GET", _resource_path(ref), query=_summary_query(ref)).get("tags") or []
        tags = [t for t in have if t not in remove] + [t for t in add if t not in have and t not in remove]
        return self.patch(ref, tags=tags, notes=notes)

    def export_model(self, model_id, path=None):
        """GET /v1/models/{id}/export: the model file's bytes, also written
        to path when given."""
        data = self.request("GET", "/v1/models/%s/export" % _q(model_id), raw=True)
        if path is not None:
            with open(path, "wb") as f:
                f.write(data)
        return data

    def import_model(self, data, name=None):
        """POST /v1/models/import: add a model file trained elsewhere. data:
        the bytes, or a path to the file. Returns the new model."""
        if not isinstance(data, (bytes, bytearray)):
            with open(data, "rb") as f:
                data = f.read()
        return self.request("POST", "/v1/models/import", bytes(data), {"name": name})

    # -- datasets --

    def upload_dataset(self, t, y=None, sigma=None, name=None, notes=None):
        """POST /v1/datasets: a measured run. Either t (times) and y
        ({"x": [...], "theta": [...]}: any of x, theta, v, omega; None or
        NaN marks a missing sample; lists or NumPy arrays); or t alone as
        the body of POST /v1/datasets (a dict), or as the path of a CSV
        file (header t and any of the four columns, an empty cell for a
        missing sample) or of a JSON file with that body. sigma ({"x":
        0.001, ...}), name and notes (not with a CSV file) are added or
        replace the body's.
        Returns the dataset's summary (id, n_points, columns, sigma)."""
        extra = {"sigma": sigma, "name": name, "notes": notes}
        if isinstance(t, (str, bytes, os.PathLike)) and not str(t).endswith(".json"):
            if notes is not None:
                raise ValueError("notes go with a JSON upload: the CSV form takes name and sigma only")
            with open(t, "rb") as f:
                data = f.read()
            query = {"name": name}
            query.update({"sigma." + k: v for k, v in (sigma or {}).items()})
            return self.request("POST", "/v1/datasets", data, query, ctype="text/csv")
        if isinstance(t, (str, bytes, os.PathLike)):
            with open(t) as f:
                body = json.load(f)
        elif isinstance(t, dict):
            body = dict(t)
        else:
            body = {"t": _floats(t), "y": {k: _floats(v) for k, v in (y or {}).items()}}
        body.update({k: v for k, v in extra.items() if v is not None})
        return self.request("POST", "/v1/datasets", body)

    def dataset(self, ds_id, fields=None, format=None):
        """GET /v1/datasets/{id}: the samples (t, y with None where missing,
        missing counts) as a Result; format="csv" returns the CSV text."""
        doc = self.request("GET", "/v1/datasets/" + _q(ds_id), query={"fields": fields, "format": format})
        return doc if isinstance(doc, str) else Result(doc)

    def datasets(self, limit=None, cursor=None, **filters):
        """GET /v1/datasets: one page of summaries, newest first; filters:
        tag, name_prefix, created_after, created_before."""
        return self._list("/v1/datasets", limit, cursor, filters)

    def iter_datasets(self, limit=100, **filters):
        """Every dataset, newest first, page after page."""
        return self._pages(lambda limit, cursor: self.datasets(limit, cursor, **filters), limit)

    def delete_dataset(self, ds_id, cascade=False):
        """DELETE /v1/datasets/{id}; cascade=True also deletes the fits that
        use it (else a dataset in use is a 409)."""
        self.request("DELETE", "/v1/datasets/" + _q(ds_id), query={"cascade": True if cascade else None})

    # -- fits --

    def fit(self, spec, wait=False, progress=None, timeout=None):
        """POST /v1/fits: queue a least-squares fit ({"dataset_id": ... |
        "dataset_ids": [...] | "dataset": {...}, "free": [...], "params",
        "y0", "initial", "bounds"}). Returns the fit document (its "id" for
        wait() and get_fit()); wait=True waits for it and returns the result
        (estimates, correlation, chi2_reduced, simulation_id, ...)."""
        doc = self.request("POST", "/v1/fits", spec)
        return self.wait(doc["id"], progress=progress, timeout=timeout) if wait else doc

    def get_fit(self, fit_id, residuals=False):
        """GET /v1/fits/{id}: status, progress and, once succeeded, the
        estimates; residuals=True adds the residuals per run."""
        return self.request("GET", "/v1/fits/" + _q(fit_id), query={"residuals": True if residuals else None})

    def fits(self, limit=None, cursor=None, **filters):
        """GET /v1/fits: one page, newest first; filters: tag, status,
        created_after, created_before."""
        return self._list("/v1/fits", limit, cursor, filters)

    def cancel_fit(self, fit_id):
        """POST /v1/fits/{id}/cancel."""
        return self.request("POST", "/v1/fits/%s/cancel" % _q(fit_id))

    def delete_fit(self, fit_id):
        """DELETE /v1/fits/{id}."""
        self.request("DELETE", "/v1/fits/" + _q(fit_id))

    # -- sweeps --

    def sweep(self, spec, wait=False, progress=None, timeout=None, interval=0.5):
        """POST /v1/sweeps: many runs of one base spec ({"base": SIM_SPEC,
        "vary": {"y0.theta": [...] | {"linspace": [a, b, n]} | ...}, "mode":
        "grid" | "zip"}). A small sweep comes back done (201) with its
        "columns": {name: [one value per run]} (the varied fields, status,
        final.x ..., max_abs.theta, events.NAME.count ...), a dict of lists
        that to_numpy() and to_pandas() take; a large one is a job (202):
        wait=True follows it to the end."""
        doc = Result(self.request("POST", "/v1/sweeps", spec))
        if wait and doc["status"] not in TERMINAL:
            self.wait(doc["id"], progress=progress, timeout=timeout, interval=interval)
            return self.get_sweep(doc["id"])
        if wait and doc["status"] != "succeeded":
            raise JobFailed(doc)
        return doc

    def get_sweep(self, sweep_id, format=None):
        """GET /v1/sweeps/{id}: status, progress and the columns; format="csv"
        returns the CSV text (one row per run)."""
        doc = self.request("GET", "/v1/sweeps/" + _q(sweep_id), query={"format": format})
        return doc if isinstance(doc, str) else Result(doc)

    def sweeps(self, limit=None, cursor=None, **filters):
        """GET /v1/sweeps: one page, newest first, without the columns;
        filters: tag, status, created_after, created_before."""
        return self._list("/v1/sweeps", limit, cursor, filters)

    def iter_sweeps(self, limit=100, **filters):
        """Every sweep, newest first, page after page."""
        return self._pages(lambda limit, cursor: self.sweeps(limit, cursor, **filters), limit)

    def sweep_run(self, sweep_id, i, fields=None, format=None):
        """GET /v1/sweeps/{id}/runs/{i}: run i as a simulation (recomputed)."""
        doc = self.request("GET", "/v1/sweeps/%s/runs/%d" % (_q(sweep_id), int(i)),
                           query={"fields": fields, "format": format})
        return doc if isinstance(doc, str) else Result(doc)

    def cancel_sweep(self, sweep_id):
        """POST /v1/sweeps/{id}/cancel."""
        return self.request("POST", "/v1/sweeps/%s/cancel" % _q(sweep_id))

    def delete_sweep(self, sweep_id):
        """DELETE /v1/sweeps/{id} (a running one is stopped)."""
        self.request("DELETE", "/v1/sweeps/" + _q(sweep_id))

    # -- the job queue --

    def jobs(self, limit=None, cursor=None):
        """GET /v1/jobs: one page of the job queue, {"items": [...],
        "next_cursor": str or None}: the running trainings, fits and sweeps,
        then the queued ones in the order the workers will take them. Each
        item: kind ("model": a training, "fit", "sweep"), id, name, state,
        queue_position (1: the next to start; None while running), progress,
        work, estimated_start (RFC 3339) and estimated_start_in_s (None when
        it cannot be reckoned yet), href."""
        return self.request("GET", "/v1/jobs", query={"limit": limit, "cursor": cursor})

    def iter_jobs(self, limit=100):
        """Every job of the queue, running first, page after page."""
        return self._pages(lambda limit, cursor: self.jobs(limit, cursor), limit)

    # -- helpers --

    _FILTERS = ("tag", "status", "name_prefix", "created_after", "created_before")

    def _list(self, path, limit, cursor, filters):
        unknown = set(filters) - set(self._FILTERS)
        if unknown:
            raise TypeError("unknown filter %s (lists take %s)" % (", ".join(sorted(unknown)), ", ".join(self._FILTERS)))
        tag = filters.get("tag")
        query = dict(filters, limit=limit, cursor=cursor, tag=[tag] if isinstance(tag, str) else tag)
        return self.request("GET", path, query=query)

    @staticmethod
    def _pages(fetch, limit):
        cursor = None
        while True:
            page = fetch(limit=limit, cursor=cursor)
            yield from page["items"]
            cursor = page.get("next_cursor")
            if not cursor:
                return


_PREFIXES = {"sim_": "/v1/simulations/", "ds_": "/v1/datasets/", "fit_": "/v1/fits/", "swp_": "/v1/sweeps/"}


def _resource_path(ref):
    """The path of the resource a reference names (a model for anything
    that is not a sim_, ds_, fit_ or swp_ id)."""
    ref = str(ref)
    for prefix, path in _PREFIXES.items():
        if ref.startswith(prefix):
            return path + _q(ref)
    return "/v1/models/" + _q(ref)


def _summary_query(ref):
    """A GET that needs no series: simulations and datasets take fields=summary."""
    return {"fields": "summary"} if str(ref).startswith(("sim_", "ds_")) else None


def _floats(v):
    """A list of floats (None for None or NaN: a missing sample) from any
    sequence, a NumPy array included, without needing NumPy."""
    out = []
    for x in v:
        x = None if x is None else float(x)
        out.append(None if x is None or x != x else x)
    return out


def _print_progress(m):
    p = m.get("progress") or {}
    if m.get("status") == "queued" and m.get("queue_position"):
        eta = m.get("estimated_start_in_s")
        sys.stderr.write("\r%s queued    position %s%s   " % (
            m.get("id"), m.get("queue_position"), "  starts in about %.0fs" % eta if eta is not None else ""))
        sys.stderr.flush()
        return
    if str(m.get("id", "")).startswith("swp_"):
        sys.stderr.write("\r%s %-9s runs %s/%s   " % (
            m.get("id"), m.get("status"), p.get("runs_done", "-"), p.get("n_runs", "-")))
        sys.stderr.flush()
        return
    if str(m.get("id", "")).startswith("fit_"):
        sys.stderr.write("\r%s %-9s iteration %s  cost %s   " % (
            m.get("id"), m.get("status"), p.get("iteration", "-"), p.get("cost", "-")))
        sys.stderr.flush()
        return
    frac = p.get("fraction") or 0.0
    bar = "#" * int(frac * 30)
    eta = p.get("eta_s")
    sys.stderr.write("\r%s %-9s [%-30s] %5.1f%%  epoch %s/%s%s   " % (
        m.get("id"), m.get("status"), bar, 100 * frac, p.get("epoch"), p.get("epochs_total"),
        "  eta %.0fs" % eta if eta is not None else ""))
    sys.stderr.flush()
