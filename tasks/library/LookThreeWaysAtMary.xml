<Task name="LookThreeWaysAtMary" priority="0.5" permanent="0" replay="0" description="The three kinds of remote Action (§5.6.1) between this robot's base pool and the PTU pool of another robot, MARY, through the robots' bridges (docs/bridge.md): mutual, monitored, unmonitored, one set each, as LookThreeWays.xml does within one robot">
  <Action filename="LookTogetherWithMary.xml" order="0" wall="1" last="0"/>
  <Action filename="LookWhileMaryLooks.xml" order="1" wall="1" last="0"/>
  <Action filename="LookSometimeMary.xml" order="2" wall="0" last="1"/>
</Task>
