-- The height-selection table of a `bumpsweep limit` run: one row per
-- configuration, keyed by whatever the sweep varies. The swept parameters
-- are the columns with a dot in their name (`bump.lateral`, `deck.girder`,
-- `bump.sides` ...), in the sweep's axis order; `criterion` is always there,
-- so a sweep of the height alone gives its one row too. Replace $DIR by the
-- output directory (duckdb -c "$(sed "s|\$DIR|results/limit-study|" height_selection.sql)").
SELECT COLUMNS('[.]|^criterion$'),
       moment_basis,
       round(100 * limit_height_m, 1)       AS limit_cm,
       round(100 * min_useful_height_m, 1)  AS useful_cm,
       round(100 * recommended_height_m, 1) AS recommended_cm,
       recommended_by,
       status
FROM read_parquet('$DIR/limits.parquet')
ORDER BY ALL;
