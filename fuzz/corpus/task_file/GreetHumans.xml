<Task name="GreetHumans" priority="0.7" permanent="1" replay="0" description="Experiment 6 (§7.2.4, Fig. 7.15): greet people who stop by the robot, while other Tasks go on">
  <Action filename="WatchForGreeting.xml" order="0" wall="0" last="1"/>
</Task>
