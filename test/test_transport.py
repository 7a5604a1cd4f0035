"""sim_node's choice of Fast DDS publication mode: asynchronous unless the user chose one."""
from impetus_ros.ros.transport import PUBLICATION_MODE, prefer_asynchronous_publishing, publication_mode


def test_unset_or_empty_becomes_asynchronous():
    for env in ({}, {PUBLICATION_MODE: ""}):
        assert prefer_asynchronous_publishing(env) == "ASYNCHRONOUS"
        assert env[PUBLICATION_MODE] == "ASYNCHRONOUS" and publication_mode(env) == "ASYNCHRONOUS"


def test_a_mode_the_user_set_is_kept():
    for mode in ("SYNCHRONOUS", "AUTO"):
        env = {PUBLICATION_MODE: mode}
        assert prefer_asynchronous_publishing(env) == mode and env == {PUBLICATION_MODE: mode}


def test_unset_reports_rmw_default():
    assert publication_mode({}).startswith("SYNCHRONOUS")


def test_a_mode_rmw_does_not_know_is_reported_as_the_default_it_falls_back_to():
    env = {PUBLICATION_MODE: "BOGUS"}
    assert prefer_asynchronous_publishing(env) == "BOGUS"  # the user's, left for rmw to refuse
    assert publication_mode(env).startswith("SYNCHRONOUS") and "'BOGUS'" in publication_mode(env)
