<ActionPool format="1" resource="ptu" nextTask="1" nextAction="1" nextRun="3145729" paused="0" robotPaused="0" tAve="5" tAveRuns="0" rng="1" selections="0">
</ActionPool>
