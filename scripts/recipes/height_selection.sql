-- The height-selection table of a `bumpsweep limit` run: one row per
-- configuration of the swept non-height parameters. Replace $DIR by the
-- output directory (duckdb -c "$(sed "s|\$DIR|results/limit-study|" height_selection.sql)").
SELECT "bump.lateral"            AS lateral_m,
       "vehicle.body_mass"       AS body_mass_kg,
       "bridge.span"             AS span_m,
       round(100 * limit_height_m, 1)       AS limit_cm,
       round(100 * min_useful_height_m, 1)  AS useful_cm,
       round(100 * recommended_height_m, 1) AS recommended_cm,
       recommended_by,
       status
FROM read_parquet('$DIR/limits.parquet')
ORDER BY span_m, body_mass_kg, lateral_m;
