"""Access control in a real Chromium: sign in, the pages under the CSP, a token made on the
Tokens page, the CSRF header sent by the pages' own scripts, and a page of another origin
refused when it tries to change something."""

from __future__ import annotations

import re

import httpx
import pytest
from playwright.sync_api import expect

from tests.browser.conftest import PAGE_SHOWN_TIMEOUT_MS, VIEWPORT, shown, start_auth_server, stop_server

pytestmark = pytest.mark.browser
PASSWORD = "a long lab password"


@pytest.fixture(scope="module")
def auth_server(tmp_path_factory):
    url, proc = start_auth_server(tmp_path_factory.mktemp("ddfs-auth"), {"erin": "engineer", "vera": "viewer"}, PASSWORD)
    try:
        yield url
    finally:
        stop_server(proc)


def watch(pg) -> list[str]:
    problems: list[str] = []
    pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: problems.append(f"uncaught: {e}"))
    return problems


def test_sign_in_pages_token_and_csrf(browser, auth_server, screenshots):
    context = browser.new_context(viewport=VIEWPORT, base_url=auth_server)
    pg = context.new_page()
    problems = watch(pg)
    try:
        pg.goto("/jobs")
        assert re.search(r"/login\?next=/jobs$", pg.url)
        pg.fill("input[name=name]", "erin")
        pg.fill("input[name=password]", "wrong password")
        pg.click("#login-submit")
        pg.wait_for_selector("#login-error:not([hidden])")
        assert "wrong user name or password" in pg.inner_text("#login-error")
        problems.remove(next(p for p in problems if "401" in p))  # the refused sign-in, on purpose
        pg.fill("input[name=password]", PASSWORD)
        pg.click("#login-submit")
        pg.wait_for_url(re.compile(r"^http://[^/]+/jobs$"))
        assert "erin (engineer)" in pg.inner_text("header")

        pg.goto("/tokens")
        pg.fill("input[name=label]", "nightly import")
        pg.select_option("select[name=scope]", "write")
        pg.click("#token-submit")
        pg.wait_for_selector("#token-created:not([hidden])")
        secret = pg.inner_text("#token-secret").strip()
        pg.wait_for_selector("#tokens-table tbody tr")
        assert "nightly import" in pg.inner_text("#tokens-table")
        pg.screenshot(path=str(screenshots / "tokens.png"), full_page=True)

        # The token works for a script; the pages then show what it made.
        api = httpx.Client(base_url=f"{auth_server}/api/v1", headers={"Authorization": f"Bearer {secret}"}, timeout=30)
        rig = api.post("/rigs/presets/paper").json()
        csv = "time [s],u1 [V],y1 [m]\n" + "".join(f"{i / 1000},{(i % 7) / 7},{(i % 5) * 1e-6}\n" for i in range(500))
        ds = api.post("/datasets", data={"kind": "sweep_sine", "meta": '{"inputs": ["u1"], "outputs": ["y1"]}'},
                      files={"file": ("run.csv", csv.encode())}).json()
        # Each page under the CSP until its scripts have shown what they fetch: the placeholders
        # replaced, and where there are none, what replaces them (the plot, the token's row).
        drawn = {f"/datasets/{ds['id']}": ".js-plotly-plot", "/tokens": "#tokens-table tbody tr"}
        for path in ("/", "/datasets", f"/datasets/{ds['id']}", f"/rigs/{rig['id']}", "/jobs", "/tokens"):
            pg.goto(path)
            shown(pg)
            if path in drawn:
                expect(pg.locator(drawn[path]).first).to_be_visible(timeout=PAGE_SHOWN_TIMEOUT_MS)

        # The pages' own API client sends the CSRF token; without it the same call is refused.
        status = pg.evaluate("""async () => {
            const { api } = await import('/static/js/api.js');
            const rig = await api('rigs/presets/paper', { method: 'POST', query: { name: 'from the page' } });
            const bare = await fetch('/api/v1/rigs/presets/paper?name=bare', { method: 'POST' });
            return [rig.name, bare.status];
        }""")
        assert status == ["from the page", 403]
        problems[:] = [p for p in problems if "403" not in p]  # the bare call, refused on purpose
        pg.click("#sign-out")
        pg.wait_for_url(re.compile(r"^http://[^/]+/login$"))
        assert httpx.get(f"{auth_server}/api/v1/rigs", timeout=30).status_code == 401
    finally:
        context.close()
    assert not problems, problems


def sign_in(context, name: str):
    pg = context.new_page()
    pg.goto("/login")
    pg.fill("input[name=name]", name)
    pg.fill("input[name=password]", PASSWORD)
    pg.click("#login-submit")
    pg.wait_for_url(re.compile(r"^http://[^/]+/$"))
    return pg


def test_a_viewer_sees_no_start_button_and_no_write_control(browser, auth_server):
    engineer = browser.new_context(viewport=VIEWPORT, base_url=auth_server)
    try:  # a rig to look at, made by an engineer through the page's own API client
        rig = sign_in(engineer, "erin").evaluate("""async () => {
            const { api } = await import('/static/js/api.js');
            return api('rigs/presets/paper', { method: 'POST', query: { name: 'viewed rig' } });
        }""")
    finally:
        engineer.close()
    context = browser.new_context(viewport=VIEWPORT, base_url=auth_server)
    pg = sign_in(context, "vera")
    problems = watch(pg)
    try:
        assert "vera (viewer)" in pg.inner_text("header")
        for path in ("/", "/jobs", "/datasets", f"/rigs/{rig['id']}", f"/rigs/{rig['id']}/campaign"):
            pg.goto(path)
            shown(pg)  # what the scripts add (a job form's Start) is in the page; the campaign's forms come with it
            starts = pg.get_by_role("button", name=re.compile(r"^(Start|Run|Upload|Add|Save|Apply)", re.I))
            visible = [starts.nth(i).inner_text() for i in range(starts.count()) if starts.nth(i).is_visible()]
            assert not visible, f"{path} shows a viewer the write control(s) {visible}"
        pg.goto("/jobs")
        assert "viewer role" in pg.inner_text("main")  # says why, in the words of how she signed in
    finally:
        context.close()
    assert not problems, problems


def test_a_page_of_another_origin_cannot_write(browser, server):
    """A malicious site's page (served here by Playwright as http://attacker.test, without any
    CSP) fires a body-less POST and a form post at the lab server running with auth off: both
    are refused by their Origin, and nothing is created. (Chromium may also block the fetch on
    its own, as a public page reaching a loopback address; the form post it lets through.)"""
    target = f"{server}/api/v1/rigs/presets/paper?name=forged"
    html = f"""<!doctype html><form id=f method=post action="{target}"></form>
<script>fetch("{target}", {{method: "POST", mode: "no-cors"}}).finally(() => document.title = "sent")</script>"""
    context = browser.new_context(viewport=VIEWPORT)
    context.route("http://attacker.test/**", lambda route: route.fulfill(status=200, content_type="text/html", body=html))
    pg = context.new_page()
    try:
        pg.goto("http://attacker.test/")
        pg.wait_for_function("document.title === 'sent'")
        with pg.expect_navigation() as nav:
            pg.evaluate("document.getElementById('f').submit()")
        response = nav.value
        assert response.status == 403 and "another origin" in response.text()
    finally:
        context.close()
    names = [r["name"] for r in httpx.get(f"{server}/api/v1/rigs", params={"limit": 500}, timeout=30).json()["items"]]
    assert "forged" not in names
