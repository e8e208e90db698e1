"""People in the dashboard, through Chromium: the key dialog says the API's own refusal, a
person signs in with a Shimcast account, a write with and without the CSRF token, sign-out,
and the admins' /users page in German."""

import pytest

pytestmark = pytest.mark.browser
PASSWORD = "correct horse battery"


def test_a_wrong_key_is_refused_in_the_dialog_with_the_apis_words(tab):
    tab.open("/")
    tab.page.click("#signin-button")
    tab.page.fill("#signin-key", "sck_not-a-key-at-all")
    tab.page.click("#signin-form button[type=submit]")
    tab.page.wait_for_selector("#signin-error:not([hidden])")
    assert "unknown API key" in tab.page.inner_text("#signin-error")
    assert tab.page.get_attribute("#signin-button", "data-signed-in") == "0"
    assert tab.page.is_visible("dialog[open]")


def test_a_person_signs_in_writes_with_the_csrf_token_and_signs_out(tab, server):
    made = server.api(
        "POST",
        "/api/v1/users",
        "admin",
        json={"login": "tess", "role": "technician", "password": PASSWORD},
    )
    assert made.status_code in (201, 409), made.text
    tab.open("/")
    tab.page.click("#signin-button")
    tab.page.fill("#signin-login", "tess")
    tab.page.fill("#signin-password", "not her password")
    tab.page.click("#signin-account button[type=submit]")
    tab.page.wait_for_selector("#signin-error:not([hidden])")
    assert "wrong password" in tab.page.inner_text("#signin-error")
    tab.page.fill("#signin-password", PASSWORD)
    tab.page.click("#signin-account button[type=submit]")
    tab.page.wait_for_function("document.body.dataset.ready === '1'")
    tab.page.wait_for_function("document.getElementById('signin-button').dataset.signedIn === '1'")
    assert "tess" in tab.page.inner_text("#signin-button")
    statuses = tab.page.evaluate(
        """async () => {
          const csrf = document.cookie.split('; ').find((c) => c.startsWith('shimcast_csrf='))
            .split('=')[1];
          const performed_at = new Date().toISOString();
          const body = JSON.stringify({performed_at, shim_change_mm: -0.01});
          const url = '/api/v1/heads/DSH-0001/axes/A/adjustments';
          const headers = {'Content-Type': 'application/json'};
          const bare = await fetch(url, {method: 'POST', headers, body});
          const signed = {...headers, 'X-CSRF-Token': csrf};
          const withToken = await fetch(url, {method: 'POST', headers: signed, body});
          return [bare.status, withToken.status, (await withToken.json()).technician];
        }"""
    )
    assert statuses == [403, 201, "tess"]
    assert "shimcast_session" not in tab.page.evaluate("document.cookie")  # HttpOnly
    tab.page.click("#signin-button")
    tab.page.wait_for_function("document.body.dataset.ready === '1'")
    tab.page.wait_for_function("document.getElementById('signin-button').dataset.signedIn === '0'")
    # The browser logs the wrong password's 401 and the bare write's 403 it was made to get.
    deliberate = ("401 (Unauthorized)", "403 (Forbidden)")
    assert [e for e in tab.errors if not e.endswith(deliberate)] == []


def test_the_users_page_in_german(tab, server):
    tab.page.goto(server.base_url + "/")
    tab.page.evaluate("localStorage.setItem('shimcast.lang', 'de')")
    tab.open("/")
    tab.sign_in(server.keys["admin"])
    tab.open("/users")
    tab.page.wait_for_selector("#user-list table, #user-list p")
    assert tab.page.inner_text("h1") == "Personen und Schlüssel"
    assert tab.page.locator("#key-list table").count() == 1
    tab.page.fill("#key-name", "gateway-turin")
    tab.page.click("#key-form button[type=submit]")
    tab.page.wait_for_selector("#new-key:not([hidden])")
    assert "sck_" in tab.page.inner_text("#new-key")
    # The list is read again after the key is shown: wait for it rather than read it at once.
    tab.page.wait_for_function(
        "document.getElementById('key-list').innerText.includes('gateway-turin')",
        timeout=20_000,
    )
    assert tab.errors == []
