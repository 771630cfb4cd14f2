# Start and stop a throw-away PostgreSQL cluster (sourced by .ci/run).
# pg_start exports CJW_POSTGRES_URL (no database name: the tests create their own).
pg_start() {
    PG_BIN=$(dirname "$(ls /usr/lib/postgresql/*/bin/initdb | sort | tail -1)")
    PG_DIR=$(mktemp -d /tmp/cjw-ci-pg.XXXXXX)
    PG_PORT=${CJW_PG_PORT:-54329}
    local run=(sh -c)
    if [ "$(id -u)" = 0 ]; then
        chown postgres "$PG_DIR"
        run=(su postgres -s /bin/sh -c)
    fi
    "${run[@]}" "$PG_BIN/initdb -D $PG_DIR/data -A trust -U cjw >$PG_DIR/initdb.log 2>&1"
    "${run[@]}" "$PG_BIN/pg_ctl -D $PG_DIR/data -l $PG_DIR/server.log -w -o '-p $PG_PORT -k $PG_DIR -c listen_addresses=127.0.0.1' start >/dev/null"
    export CJW_POSTGRES_URL="postgresql://cjw@127.0.0.1:$PG_PORT"
    PG_RUN=("${run[@]}")
}

pg_stop() {
    [ -n "${PG_DIR:-}" ] || return 0
    "${PG_RUN[@]}" "$PG_BIN/pg_ctl -D $PG_DIR/data -m immediate stop" >/dev/null 2>&1 || true
    rm -rf "$PG_DIR"
}
