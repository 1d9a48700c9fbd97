-- Dynamic amplification against obstacle height over the whole sweep:
-- mean, spread and worst DAF of the peak moment per height.
SELECT bump_height_m,
       count(*)               AS scenarios,
       avg(daf)               AS mean_daf,
       min(daf)               AS min_daf,
       max(daf)               AS max_daf
FROM read_parquet('$DIR/summary/**/*.parquet')
WHERE status = 'ok'
GROUP BY bump_height_m
ORDER BY bump_height_m;
