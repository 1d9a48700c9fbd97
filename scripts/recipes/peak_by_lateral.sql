-- Where across the deck the studied girder is loaded hardest: the largest
-- peak moment and design-moment utilisation per lateral position. (With the
-- space model, add `governing_girder` to the SELECT and the GROUP BY.)
SELECT lateral_m,
       count(*)                 AS scenarios,
       max(eta)                 AS eta,
       max(peak_moment_Nm)      AS max_peak_moment_Nm,
       max(moment_utilisation)  AS max_utilisation
FROM read_parquet('$DIR/summary/**/*.parquet')
WHERE status = 'ok'
GROUP BY lateral_m
ORDER BY lateral_m;
