"""Health, OpenAPI and the problem+json error shape."""


def test_health_reports_database(client, migrated_db):
    r = client.get("/api/v1/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["database"] in {"sqlite", "postgresql"}
    assert body["migration"] is not None


def test_openapi_lists_the_endpoints(client):
    paths = client.get("/openapi.json").json()["paths"]
    for p in ["/api/v1/health", "/api/v1/rigs", "/api/v1/rigs/{rig_id}", "/api/v1/rigs/{rig_id}/revisions",
              "/api/v1/datasets", "/api/v1/datasets/{dataset_id}", "/api/v1/datasets/{dataset_id}/data",
              "/api/v1/datasets/{dataset_id}/file"]:
        assert p in paths, p
    assert client.get("/docs").status_code == 200


def test_unknown_route_is_a_problem(client):
    r = client.get("/api/v1/nothing-here")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("application/problem+json")
    assert set(r.json()) >= {"title", "status", "detail"}


def test_validation_error_names_the_field(client):
    r = client.get("/api/v1/datasets", params={"limit": "many"})
    assert r.status_code == 422
    body = r.json()
    assert body["status"] == 422 and "limit" in body["detail"]
