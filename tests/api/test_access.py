"""Access control with DDFS_AUTH=on: roles, sessions with CSRF, API tokens, and the checks that
hold with auth on or off (Host, Origin, security headers)."""

from __future__ import annotations

import pytest
from fastapi.routing import iter_route_contexts
from fastapi.testclient import TestClient

from ddfs.api.access import current_principal, page_principal
from ddfs.services import access
from ddfs.storage.database import session_scope
from tests.api.helpers import sweep_csv, upload

PASSWORD = "correct horse battery"
#: Routes that answer without credentials, and why.
PUBLIC = {
    "/api/v1/health",        # liveness for load balancers and compose
    "/api/v1/auth/login",    # where credentials are presented
    "/login",                # the sign-in page
    "/theme.css",            # colours, no data
    "/vendor/plotly.min.js",  # the Plotly bundle, no data
    "/openapi.json", "/docs", "/docs/oauth2-redirect", "/redoc",  # the API's shape, no data
}


@pytest.fixture
def auth_app(settings, db):
    from ddfs.app import create_app

    application = create_app(settings.model_copy(update={"auth": "on"}))
    _, factory = db
    application.state.session_factory = factory
    with session_scope(factory, write=True) as s:
        for name, role in (("vera", "viewer"), ("emil", "engineer"), ("ada", "admin")):
            access.add_user(session=s, name=name, role=role, password=PASSWORD)
    return application


@pytest.fixture
def anon(auth_app):
    with TestClient(auth_app, raise_server_exceptions=False) as c:
        yield c


def token_for(app, user: str, scope: str) -> str:
    with session_scope(app.state.session_factory, write=True) as s:
        return access.create_token(session=s, user_name=user, scope=scope, label="test")[1]


def bearer(app, user: str, scope: str) -> TestClient:
    c = TestClient(app, raise_server_exceptions=False)
    c.headers["Authorization"] = f"Bearer {token_for(app, user, scope)}"
    return c


def signed_in(app, user: str) -> TestClient:
    c = TestClient(app, raise_server_exceptions=False)
    r = c.post("/api/v1/auth/login", json={"name": user, "password": PASSWORD})
    assert r.status_code == 200, r.text
    return c


def _dependency_calls(dependant) -> set:
    calls = {dependant.call}
    for sub in dependant.dependencies:
        calls |= _dependency_calls(sub)
    return calls


def _filled(path: str) -> str:
    import re

    return re.sub(r"\{[^}]+\}", "1", path)


def test_no_route_ships_unprotected(auth_app, anon):
    """Every route of the app either needs a principal or is on the PUBLIC list; and asked for
    without credentials, each protected one answers 401 (API) or sends to /login (pages)."""
    seen = set()
    for route in iter_route_contexts(auth_app.routes):
        if route.path == "/static":
            continue  # the frontend's files, no data
        seen.add(route.path)
        if route.path in PUBLIC:
            continue
        dependant = getattr(route, "dependant", None)
        guarded = _dependency_calls(dependant) & {current_principal, page_principal} if dependant else set()
        assert guarded, f"{route.path} has no access check"
        for method in route.methods:
            r = anon.request(method, _filled(route.path), follow_redirects=False)
            if page_principal in guarded:
                assert r.status_code == 303 and r.headers["location"].startswith("/login?next="), (method, route.path, r.status_code)
            else:
                assert r.status_code == 401, (method, route.path, r.status_code)
                assert r.headers["www-authenticate"].startswith("Bearer")
                assert r.headers["content-type"] == "application/problem+json"
    assert {"/api/v1/datasets", "/api/v1/jobs", "/api/v1/rigs", "/", "/tokens"} <= seen


def test_every_route_that_takes_a_body_bounds_it_and_authenticates_first(auth_app):
    """A route taking POST, PUT, PATCH or DELETE is a BoundedRoute: its body has its route's
    limit and is read after the sender is authenticated; only the sign-in is public."""
    from ddfs.api.request_body import BoundedRoute, body_kind

    kinds = {}
    for route in iter_route_contexts(auth_app.routes):
        if set(getattr(route, "methods", None) or ()) & {"POST", "PUT", "PATCH", "DELETE"}:
            original = getattr(route, "original_route", route)
            assert isinstance(original, BoundedRoute), route.path
            kinds[route.path] = body_kind(route.endpoint)
    assert kinds.pop("/api/v1/auth/login") == "sign_in" and kinds.pop("/api/v1/datasets") == "upload"
    assert kinds.pop("/api/v1/datasets/proposal") == "upload"  # a file's head, for the import step
    assert set(kinds.values()) == {"json"}


def test_openapi_declares_the_schemes(anon):
    doc = anon.get("/openapi.json").json()
    schemes = doc["components"]["securitySchemes"]
    assert schemes["bearerToken"] == {"type": "http", "scheme": "bearer", "description": schemes["bearerToken"]["description"]}
    assert schemes["sessionCookie"]["in"] == "cookie" and schemes["sessionCookie"]["name"] == "ddfs_session"
    assert doc["paths"]["/api/v1/datasets"]["post"]["security"]
    assert "security" not in doc["paths"]["/api/v1/health"]["get"]


def test_roles(auth_app):
    viewer, engineer, admin = (bearer(auth_app, u, "write" if u != "vera" else "read") for u in ("vera", "emil", "ada"))
    r = engineer.post("/api/v1/rigs/presets/paper")
    assert r.status_code == 201, r.text
    rig_id = r.json()["id"]
    assert viewer.get(f"/api/v1/rigs/{rig_id}").status_code == 200
    r = viewer.patch(f"/api/v1/rigs/{rig_id}", json={"description": "x"})
    assert r.status_code == 403 and "write token" in r.json()["detail"]
    assert engineer.patch(f"/api/v1/rigs/{rig_id}", json={"description": "x"}).status_code == 200
    r = engineer.delete(f"/api/v1/rigs/{rig_id}")
    assert r.status_code == 403 and "admin role" in r.json()["detail"]
    assert admin.delete(f"/api/v1/rigs/{rig_id}").status_code == 204
    assert viewer.get("/api/v1/users").status_code == 403
    assert {u["name"] for u in admin.get("/api/v1/users").json()} == {"vera", "emil", "ada"}


def test_read_token_reads_and_cannot_write(auth_app):
    c = bearer(auth_app, "emil", "read")
    assert c.get("/api/v1/datasets").status_code == 200
    r = upload(c, sweep_csv(n=100)[0])
    assert r.status_code == 403 and "write token" in r.json()["detail"]
    assert c.get("/api/v1/datasets").json()["total"] == 0


def test_viewer_cannot_hold_a_write_token(auth_app):
    with session_scope(auth_app.state.session_factory) as s, pytest.raises(access.Invalid):
        access.create_token(session=s, user_name="vera", scope="write")


def test_token_revoked_and_last_used(auth_app):
    admin = bearer(auth_app, "ada", "write")
    created = admin.post("/api/v1/tokens", json={"scope": "read", "label": "nightly"})
    assert created.status_code == 201
    secret, token_id = created.json()["token"], created.json()["id"]
    listed = {t["id"]: t for t in admin.get("/api/v1/tokens").json()}
    assert listed[token_id]["last_used_at"] is None and "token" not in listed[token_id]
    assert listed[token_id]["prefix"] == secret[:9]
    c = TestClient(auth_app, raise_server_exceptions=False, headers={"Authorization": f"Bearer {secret}"})
    assert c.get("/api/v1/rigs").status_code == 200
    assert {t["id"]: t for t in admin.get("/api/v1/tokens").json()}[token_id]["last_used_at"] is not None
    assert admin.delete(f"/api/v1/tokens/{token_id}").status_code == 204
    r = c.get("/api/v1/rigs")
    assert r.status_code == 401 and 'error="invalid_token"' in r.headers["www-authenticate"]
    assert TestClient(auth_app, headers={"Authorization": "Bearer ddfs_guess"}).get("/api/v1/rigs").status_code == 401


def test_only_an_admin_makes_tokens_for_others(auth_app):
    engineer = bearer(auth_app, "emil", "write")
    assert engineer.post("/api/v1/tokens", json={"scope": "read", "user": "vera"}).status_code == 403
    mine = engineer.post("/api/v1/tokens", json={"scope": "read"}).json()
    assert mine["user"] == "emil"
    others = bearer(auth_app, "ada", "write").post("/api/v1/tokens", json={"scope": "read", "user": "vera"}).json()
    assert engineer.delete(f"/api/v1/tokens/{others['id']}").status_code == 404  # not shown to exist
    assert {t["user"] for t in engineer.get("/api/v1/tokens").json()} == {"emil"}


def test_session_cookie_flags_and_csrf(auth_app):
    c = signed_in(auth_app, "emil")
    cookies = {h.split("=", 1)[0]: h for h in c.post("/api/v1/auth/login", json={"name": "emil", "password": PASSWORD}).headers.get_list("set-cookie")}
    assert "HttpOnly" in cookies["ddfs_session"] and "SameSite=lax" in cookies["ddfs_session"]
    assert "HttpOnly" not in cookies["ddfs_csrf"] and "SameSite=strict" in cookies["ddfs_csrf"]
    assert "Secure" not in cookies["ddfs_session"]  # plain HTTP here; set on HTTPS
    me = c.get("/api/v1/auth/me").json()
    assert {k: me[k] for k in ("name", "role", "scope", "via")} == {"name": "emil", "role": "engineer", "scope": "write", "via": "session"}
    r = c.post("/api/v1/rigs/presets/paper")
    assert r.status_code == 403 and "X-CSRF-Token" in r.json()["detail"]
    r = c.post("/api/v1/rigs/presets/paper", headers={"X-CSRF-Token": "forged"})
    assert r.status_code == 403
    r = c.post("/api/v1/rigs/presets/paper", headers={"X-CSRF-Token": c.cookies["ddfs_csrf"]})
    assert r.status_code == 201, r.text
    assert c.get("/").status_code == 200 and "emil (engineer)" in c.get("/").text
    assert c.post("/api/v1/auth/logout", headers={"X-CSRF-Token": c.cookies["ddfs_csrf"]}).status_code == 204
    assert c.get("/api/v1/auth/me").status_code == 401


def test_secure_cookie_on_https(auth_app):
    c = TestClient(auth_app, base_url="https://localhost", raise_server_exceptions=False)
    r = c.post("/api/v1/auth/login", json={"name": "ada", "password": PASSWORD})
    assert all("Secure" in h for h in r.headers.get_list("set-cookie"))
    assert r.headers["strict-transport-security"].startswith("max-age=")


def test_wrong_password_and_unknown_user_say_the_same(anon):
    a = anon.post("/api/v1/auth/login", json={"name": "emil", "password": "wrong password"})
    b = anon.post("/api/v1/auth/login", json={"name": "nobody", "password": PASSWORD})
    assert a.status_code == b.status_code == 401 and a.json()["detail"] == b.json()["detail"]


def test_sign_in_failures_back_off_per_name_and_address_and_are_limited_per_address(auth_app, anon):
    from ddfs.services.sign_in_limit import SignInLimiter

    now = [1000.0]
    auth_app.state.sign_in_limiter = SignInLimiter(free_failures=3, max_failures_per_address=6, window_s=900, clock=lambda: now[0])
    login = lambda name, password, **kw: anon.post("/api/v1/auth/login", json={"name": name, "password": password}, **kw)  # noqa: E731
    assert [login("emil", "wrong password").status_code for _ in range(3)] == [401] * 3
    refused = login("emil", PASSWORD)  # the right password too, while the pair waits
    assert refused.status_code == 429 and refused.headers["retry-after"] == "1"
    assert refused.headers["content-type"].startswith("application/problem+json") and "user name" in refused.json()["detail"]
    assert login("EMIL ", "wrong password").status_code == 429  # the same name, however spelt
    now[0] += 1.0
    assert login("emil", "wrong password").status_code == 401  # the wait over, one more try: the next wait doubles
    assert login("emil", PASSWORD).headers.get("retry-after") == "2"
    # Not a lock on the account: its owner, at another address, signs in meanwhile.
    other = TestClient(auth_app, raise_server_exceptions=False, client=("10.9.8.7", 50000))
    assert other.post("/api/v1/auth/login", json={"name": "emil", "password": PASSWORD}).status_code == 200
    # Another name from the same address still may, until the address's budget is spent.
    assert login("ada", PASSWORD).status_code == 200
    assert login("vera", "wrong password").status_code == 401
    assert login("nobody", "wrong password").status_code == 401
    after = login("ada", PASSWORD)
    assert after.status_code == 429 and "client address" in after.json()["detail"]


def test_sign_in_limiter_backs_off_forgets_after_its_window_and_stays_bounded():
    from ddfs.services.sign_in_limit import SignInLimiter, TooManySignIns

    now = [0.0]
    limiter = SignInLimiter(free_failures=2, max_failures_per_address=100, window_s=60, max_keys=50, clock=lambda: now[0])
    assert [limiter.backoff_s(n) for n in range(10)] == [0, 0, 1, 2, 4, 8, 16, 32, 60, 60]
    limiter.failed(name="emil", address="10.0.0.1")
    limiter.check(name="emil", address="10.0.0.1")  # a free failure
    limiter.failed(name="emil", address="10.0.0.1")
    with pytest.raises(TooManySignIns) as refused:
        limiter.check(name="emil", address="10.0.0.1")
    assert refused.value.headers["Retry-After"] == "1"
    limiter.check(name="emil", address="10.0.0.2")  # the same name from elsewhere: not held up
    now[0] = 1.0
    limiter.check(name="emil", address="10.0.0.1")
    for _ in range(6):
        limiter.failed(name="emil", address="10.0.0.1")
    with pytest.raises(TooManySignIns) as refused:
        limiter.check(name="emil", address="10.0.0.1")
    assert refused.value.headers["Retry-After"] == "60"  # doubled up to the window
    now[0] = 61.0  # a window without a failure: the pair is forgotten
    limiter.check(name="emil", address="10.0.0.1")
    limiter.failed(name="emil", address="10.0.0.1")
    limiter.failed(name="emil", address="10.0.0.1")
    limiter.succeeded(name="emil", address="10.0.0.1")  # a success clears the pair
    limiter.check(name="emil", address="10.0.0.1")
    for i in range(1000):  # a flood of names and addresses
        limiter.failed(name=f"user{i}", address=f"10.1.{i // 256}.{i % 256}")
    assert len(limiter) == 50


def test_pages_send_to_login_and_back(anon):
    r = anon.get("/datasets?kind=friction", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/login?next=/datasets%3Fkind%3Dfriction"
    page = anon.get("/login", params={"next": "//evil.example/"})
    assert 'data-next="/"' in page.text  # never an open redirect
    assert 'data-next="/jobs"' in anon.get("/login", params={"next": "/jobs"}).text


# --- always on, auth on or off -------------------------------------------------------------


def test_foreign_host_refused(client):
    r = client.get("/api/v1/datasets", headers={"Host": "attacker.example"})
    assert r.status_code == 400 and "DDFS_ALLOWED_HOSTS" in r.json()["detail"]
    assert client.get("/api/v1/health", headers={"Host": "127.0.0.1:8000"}).status_code == 200
    assert client.get("/api/v1/health", headers={"Host": "[::1]:8000"}).status_code == 200


def test_foreign_origin_cannot_change_anything(client):
    r = client.post("/api/v1/rigs/presets/paper", headers={"Origin": "http://evil.example"})
    assert r.status_code == 403 and "another origin" in r.json()["detail"]
    assert client.post("/api/v1/rigs/presets/paper", headers={"Origin": "null"}).status_code == 403
    assert client.post("/api/v1/rigs/presets/paper", headers={"Sec-Fetch-Site": "cross-site"}).status_code == 403
    assert client.get("/api/v1/rigs").json()["total"] == 0
    assert client.get("/api/v1/rigs", headers={"Origin": "http://evil.example"}).status_code == 200  # reads change nothing
    assert client.post("/api/v1/rigs/presets/paper", headers={"Origin": "http://testserver"}).status_code == 201


def test_security_headers_on_every_response(client):
    for path in ("/", "/datasets", "/api/v1/rigs", "/api/v1/datasets/999", "/static/js/api.js", "/theme.css", "/nowhere"):
        r = client.get(path)
        assert r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["x-frame-options"] == "DENY" and r.headers["referrer-policy"] == "same-origin"
        csp = r.headers["content-security-policy"]
        directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
        assert directives["script-src"] == "'self'" and directives["frame-ancestors"] == "'none'"
        assert "unsafe" not in directives["style-src-elem"] and directives["style-src-attr"] == "'unsafe-inline'"
        assert directives["style-src-elem"].count("'sha256-") == 2  # the empty <style> and Plotly's MapLibre CSS
    assert "strict-transport-security" not in client.get("/").headers


def test_templates_have_no_inline_script_or_style():
    from tests.pages.test_pages import FRONTEND
    import re

    for template in (FRONTEND / "templates").glob("*.html"):
        text = template.read_text()
        # A JSON data block (type="application/json") is never run, and CSP does not govern it.
        assert not re.search(r"<script(?![^>]*\b(src=|type=\"application/json\"))[^>]*>", text), f"{template.name} has an inline script"
        assert not re.search(r"<style|\sstyle=", text), f"{template.name} has an inline style"
