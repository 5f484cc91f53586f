<Task name="PhotographHuman" priority="0.8" permanent="1" replay="0" description="Experiment 2 (§7.1.2): photograph every person who passes, store the picture as their texture">
  <Action filename="WatchForHumans.xml" order="0" wall="0" last="1"/>
</Task>
