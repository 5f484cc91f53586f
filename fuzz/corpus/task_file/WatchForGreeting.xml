<Action name="Watch for visitors" objectID="1" placeholder="1" description="Holds the greet-humans Task open while its ELs watch (§7.2.4, Fig. 7.15)">
  <ELstart>
    <ADD EL_ID="10" filename="GreetTooClose.xml"/>
  </ELstart>
</Action>
