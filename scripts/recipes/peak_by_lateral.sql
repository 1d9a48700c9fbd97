-- Where across the deck the studied girder is loaded hardest: the largest
-- peak moment and design-moment utilisation per lateral position, over
-- whatever else the sweep varies. The utilisation is on the limit's basis
-- (limits.parquet `moment_basis`): "total" compares dead + vehicle with the
-- design moment (`total_moment_utilisation`), "vehicle" the vehicle's moment
-- alone (`moment_utilisation`). (With the space model, add
-- `governing_girder` to the SELECT and the GROUP BY.) Needs the `limit` run
-- in $DIR too.
WITH basis AS (SELECT any_value(moment_basis) AS moment_basis FROM read_parquet('$DIR/limits.parquet'))
SELECT lateral_m,
       count(*)                 AS scenarios,
       max(eta)                 AS eta,
       max(peak_moment_Nm)      AS max_peak_moment_Nm,
       max(CASE WHEN basis.moment_basis = 'vehicle' THEN moment_utilisation
                ELSE total_moment_utilisation END) AS max_utilisation,
       any_value(basis.moment_basis) AS moment_basis
FROM read_parquet('$DIR/summary/**/*.parquet'), basis
WHERE status = 'ok'
GROUP BY lateral_m
ORDER BY lateral_m;
