<Task name="LookThreeWays" priority="0.5" permanent="0" replay="0" description="The three kinds of remote Action (§5.6.1) between the base pool and the PTU pool, one set each: mutual (the base is held while the PTU looks around), monitored (the Task waits for the PTU, the base is free meanwhile), unmonitored (sent, and the Task goes on at once)">
  <Action filename="LookTogether.xml" order="0" wall="1" last="0"/>
  <Action filename="LookWhileFree.xml" order="1" wall="1" last="0"/>
  <Action filename="LookSometime.xml" order="2" wall="0" last="1"/>
</Task>
