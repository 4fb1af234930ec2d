// OWL 2 DL profile check with the OWL API (the check of `sec ontology check`).
// Usage: java -cp 'lib/*:.' ProfileCheck FILE...
// Prints one line per violation ("VIOLATION\t<type>\t<text>") and a last line "VIOLATIONS\t<n>".
// Exit code 0 when every file is in OWL 2 DL, 1 when some violation was found, 2 when a file does not load.
import java.io.File;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.model.OWLOntology;
import org.semanticweb.owlapi.model.OWLOntologyManager;
import org.semanticweb.owlapi.profiles.OWL2DLProfile;
import org.semanticweb.owlapi.profiles.OWLProfileReport;
import org.semanticweb.owlapi.profiles.OWLProfileViolation;

public class ProfileCheck {
    public static void main(String[] args) {
        int total = 0;
        OWLOntologyManager manager = OWLManager.createOWLOntologyManager();
        for (String name : args) {
            OWLOntology ontology;
            try {
                ontology = manager.loadOntologyFromOntologyDocument(new File(name));
            } catch (Exception e) {
                System.out.println("ERROR\t" + name + "\t" + String.valueOf(e.getMessage()).replaceAll("\\s+", " "));
                System.exit(2);
                return;
            }
            OWLProfileReport report = new OWL2DLProfile().checkOntology(ontology);
            for (OWLProfileViolation v : report.getViolations()) {
                System.out.println("VIOLATION\t" + v.getClass().getSimpleName() + "\t"
                        + v.toString().replaceAll("\\s+", " "));
                total++;
            }
            System.out.println("AXIOMS\t" + name + "\t" + ontology.getAxiomCount());
        }
        System.out.println("VIOLATIONS\t" + total);
        System.exit(total == 0 ? 0 : 1);
    }
}
