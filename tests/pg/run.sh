#!/usr/bin/env bash
# The integration suite on PostgreSQL: starts a local PostgreSQL 15 cluster on 127.0.0.1 if none runs (installing
# PostgreSQL first if the cluster is missing), creates the role `boresim` and the database `boresim_test`, exports
# BORESIM_TEST_PG_URL and runs tests/pg.rs (its own harness: it runs nothing without that URL). Fails if any test fails, or if fewer tests ran
# than tests/pg.rs declares (so a PostgreSQL suite can never pass by not running).
set -euo pipefail
cd "$(dirname "$0")/../.."

if ! command -v pg_lsclusters >/dev/null 2>&1 || ! pg_lsclusters 2>/dev/null | grep -qE '^15 +main'; then
  echo "== installing PostgreSQL"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null
fi
if ! pg_lsclusters | grep -qE '^15 +main .*online'; then
  echo "== starting the PostgreSQL 15 cluster"
  pg_ctlcluster 15 main start
fi
psql_admin() { su postgres -c "psql -v ON_ERROR_STOP=1 -qtAc \"$1\""; }
for _ in $(seq 1 50); do psql_admin "SELECT 1" >/dev/null 2>&1 && break; sleep 0.2; done
[ "$(psql_admin "SELECT 1 FROM pg_roles WHERE rolname = 'boresim'")" = 1 ] \
  || psql_admin "CREATE ROLE boresim LOGIN PASSWORD 'boresim'"
[ "$(psql_admin "SELECT 1 FROM pg_database WHERE datname = 'boresim_test'")" = 1 ] \
  || psql_admin "CREATE DATABASE boresim_test OWNER boresim"
export BORESIM_TEST_PG_URL="postgres://boresim:boresim@127.0.0.1:5432/boresim_test"
# schemas of earlier runs (each test makes one)
su postgres -c "psql -qtA -d boresim_test" <<'SQL' >/dev/null
DO $$ DECLARE s text; BEGIN
  FOR s IN SELECT nspname FROM pg_namespace WHERE nspname LIKE 't\_%' LOOP
    EXECUTE format('DROP SCHEMA %I CASCADE', s);
  END LOOP;
END $$;
SQL

# tests declared, as the test binary lists them
expected=$(cargo test -q --test pg -- --list 2>/dev/null | grep -c ': test$')
echo "== cargo test --test pg ($expected tests expected)"
log=$(mktemp)
set +e
cargo test --test pg 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
set -e
passed=$(grep -E '^test result: ' "$log" | sed -E 's/.* ([0-9]+) passed.*/\1/' | tail -1)
rm -f "$log"
if [ "$status" -ne 0 ]; then echo "PostgreSQL tests failed"; exit 1; fi
if [ "${passed:-0}" -lt "$expected" ]; then
  echo "only ${passed:-0} of $expected PostgreSQL tests ran"; exit 1
fi
echo "== PostgreSQL suite: $passed passed"
